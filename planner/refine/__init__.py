"""Path refinement after the search: shortcut (`smooth`), pull taut along features (`taut`), tighten by checked slides (`tighten`)."""
