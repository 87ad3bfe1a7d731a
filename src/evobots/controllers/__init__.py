"""Controllers map (time, sensors) to joint targets: behaviour blocks, CGP, sine gaits."""
