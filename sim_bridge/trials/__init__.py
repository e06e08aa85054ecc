"""``waggle trials``: random missions on any map (placement, runner, command line)."""
