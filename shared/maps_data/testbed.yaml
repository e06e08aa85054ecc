# The simulator's testbed world (sim_bridge.static), rasterised by
# python -m sim_bridge.export_map testbed OUT_DIR: regenerate, do not edit.
image: testbed.pgm
mode: trinary
resolution: 0.05
origin: [-0.2, -0.2, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
