"""Robot body plans: the thesis quadruped (seed 002), seed 001's creatures decoded from their
DNA, and the coursework framework's own URDF text for a DNA."""
