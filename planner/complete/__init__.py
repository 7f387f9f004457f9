"""The complete 2D fallback behind the sub-goal search: a proof of enclosure or a visibility-graph path."""
