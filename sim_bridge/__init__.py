"""The pymunk world that stands in for the physical one, bridged onto zenoh."""
