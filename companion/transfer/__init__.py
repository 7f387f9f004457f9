"""The one verified transfer of a mission, fence or rally plan (`verified`), its item rules (`validate`)
and the read-back comparison (`compare`)."""
