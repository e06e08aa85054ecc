"""Library code shared by waggle's services: messages, keys, zenoh runtime, clock, config, geometry, maps."""
