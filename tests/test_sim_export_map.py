"""The shipped testbed map file is what the simulator's testbed geometry gives, byte for byte.

``--map testbed`` loads ``shared/maps_data/testbed.{yaml,pgm}``; the simulator builds the hall from
:mod:`sim_bridge.static`. Regenerating the files here and comparing them keeps the two from drifting apart.
"""

from __future__ import annotations

import numpy as np
import pytest

from services.plan.astar import plan_path
from services.plan.costmap import CostmapParams, build_costmap
from shared.maps import TESTBED, TESTBED_MAP, OccupancyMap, load_any_map, load_map, load_testbed_map, save_map
from sim_bridge import export_map, static


def test_regenerated_testbed_map_equals_the_shipped_files(tmp_path):
    written = export_map.export(TESTBED, tmp_path)
    for suffix in (".yaml", ".pgm"):
        fresh, shipped = written.with_suffix(suffix), TESTBED_MAP.with_suffix(suffix)
        assert fresh.read_bytes() == shipped.read_bytes(), (
            f"{shipped} is stale: run python -m sim_bridge.export_map testbed {shipped.parent}")


def test_the_shipped_map_loads_as_the_simulator_rasterises_its_solid_boxes():
    shipped = load_testbed_map()
    raster = export_map.world_occupancy(static.testbed_world())
    assert shipped.source == TESTBED and load_any_map(TESTBED).source == TESTBED
    assert np.array_equal(shipped.grid, raster.grid)
    assert (shipped.resolution, shipped.origin_x, shipped.origin_y, shipped.origin_yaw) == (0.05, -0.2, -0.2, 0.0)
    # the hall's walls close it, the conveyor (7.5, 5.3) is solid, the middle of the floor is free
    assert shipped.grid[0].min() == 100 and shipped.grid[:, 0].min() == 100
    assert not shipped.is_free_world(7.5, 5.3) and shipped.is_free_world(7.5, 3.0)


@pytest.mark.parametrize("start, goal", [((1.0, 3.0), (13.0, 4.0)), ((2.0, 3.0), (12.6, 3.0)),
                                         ((3.2, 1.6), (9.0, 2.0)), ((4.5, 3.0), (7.5, 4.4)),
                                         ((1.0, 3.0), (7.5, 5.3))])
def test_astar_on_the_shipped_file_plans_as_on_the_simulators_geometry(start, goal):
    params = CostmapParams()
    on_file = plan_path(build_costmap(load_testbed_map(), params), start, goal)
    on_geometry = plan_path(build_costmap(export_map.world_occupancy(static.testbed_world()), params), start, goal)
    assert on_file.summary() == on_geometry.summary()
    assert np.array_equal(on_file.path_xy, on_geometry.path_xy)


def test_save_map_round_trips_unknown_cells_and_refuses_non_trinary(tmp_path):
    grid = np.zeros((3, 4), dtype=np.int8)
    grid[0, 1], grid[2, 3] = 100, -1
    occ = load_map(save_map(OccupancyMap(grid, resolution=0.1, origin_x=0.3, origin_y=-1.1),
                            tmp_path / "m.yaml", comment="a\nb"))
    assert occ.grid.tolist() == grid.tolist() and (occ.origin_x, occ.origin_y) == (0.3, -1.1)
    assert (tmp_path / "m.yaml").read_text().startswith("# a\n# b\nimage: m.pgm\n")
    grid[1, 1] = 40  # scale-mode value
    with pytest.raises(ValueError, match="trinary"):
        save_map(OccupancyMap(grid, resolution=0.1), tmp_path / "bad.yaml")


def test_export_map_cli(tmp_path, capsys):
    assert export_map.main([TESTBED, str(tmp_path)]) == 0
    assert (tmp_path / "testbed.pgm").is_file() and "testbed.yaml" in capsys.readouterr().out
    assert export_map.main(["depot", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "'depot'" in err
