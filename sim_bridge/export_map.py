"""Write a simulator world's static obstacles as a ROS map_server map (YAML + PGM).

    python -m sim_bridge.export_map testbed shared/maps_data

The robots plan on map files; the simulator builds its world from :mod:`sim_bridge.static`. This is the
one bridge between them: the shipped ``shared/maps_data/testbed.{yaml,pgm}`` (what ``--map testbed``
loads) is this script's output, and tests/test_sim_export_map.py regenerates it and compares the bytes,
so the robots' map and the simulated hall cannot drift apart.

A cell is occupied when its centre lies in the footprint of a solid box (one that stands on the floor:
walls, the conveyor's frame and end guards, the rack's uprights and base, the manipulator's pedestal,
table and fence); the rest of the hall's extent is free.
"""

from __future__ import annotations

import sys
from pathlib import Path

from services.plan.costmap import occupancy_from_polygons
from shared.args import ArgumentParser
from shared.maps import TESTBED, OccupancyMap, save_map
from sim_bridge.static import StaticWorld, testbed_world

RESOLUTION_M = 0.05  # [m/cell] as the planner has always rasterised the testbed

#: name -> the world it exports (only the built-in testbed is defined in code; other maps already are files)
WORLDS = {TESTBED: testbed_world}


def world_occupancy(world: StaticWorld, resolution: float = RESOLUTION_M, source: str = "") -> OccupancyMap:
    """The solid boxes of ``world`` rasterised over its extent (see the module docstring)."""
    polygons = [b.footprint() for b in world.boxes if b.is_solid]
    return occupancy_from_polygons(polygons, world.x_min, world.y_min, world.x_max, world.y_max, resolution,
                                   source=source)


def export(name: str, out_dir: str | Path) -> Path:
    """Write ``<out_dir>/<name>.yaml`` and ``<name>.pgm`` for a world of :data:`WORLDS`; returns the YAML path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    comment = (f"The simulator's {name} world (sim_bridge.static), rasterised by\n"
               f"python -m sim_bridge.export_map {name} OUT_DIR: regenerate, do not edit.")
    return save_map(world_occupancy(WORLDS[name](), source=name), out / f"{name}.yaml", comment)


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="python -m sim_bridge.export_map", description=__doc__.splitlines()[0])
    parser.add_argument("world", help=f"which world: {', '.join(WORLDS)}")
    parser.add_argument("out_dir", help="folder to write <world>.yaml and <world>.pgm into")
    args = parser.parse_args(argv)
    if args.world not in WORLDS:
        print(f"export_map: world {args.world!r} unknown (known: {', '.join(WORLDS)})", file=sys.stderr)
        return 2
    try:
        path = export(args.world, args.out_dir)
    except OSError as exc:
        print(f"export_map: cannot write into {args.out_dir}: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {path} and {path.with_suffix('.pgm').name}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
