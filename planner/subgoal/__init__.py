"""Sub-goal search (paper Sec. 2-4): the per-shape rules, their registry, the best-first search and the wall bound.

- `registry`: rule registry keyed by obstacle class;
- `rules`: the lookups, with every built-in rule registered (imports `rules2d`, `rules3d`);
- `rules2d`: 2D shapes (Sec. 3.1, 3.2); `rules3d`: 3D shapes (Sec. 4); `helpers3d`: their float helpers;
- `search`: best-first search over the alternatives; `walls`: the lower bound round full-height walls.
"""
