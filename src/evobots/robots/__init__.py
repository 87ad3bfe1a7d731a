"""Robot body plans: the thesis quadruped now, evolved creatures later (issue 6)."""
