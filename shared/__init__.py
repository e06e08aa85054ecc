"""Library code shared by waggle's services: messages, keys, zenoh runtime, clock, config, the paper's equations,
maps."""
