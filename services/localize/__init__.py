"""``waggle localize``: each robot's place on the map from its scan, as AMCL's map->odom correction."""
