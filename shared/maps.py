"""ROS map_server occupancy maps (YAML + PGM/PNG), loaded into numpy, and the maps shipped with waggle.

Follows the map_server conventions: ``image``, ``resolution`` [m/cell],
``origin`` [x, y, yaw] of the lower-left pixel, ``negate``,
``occupied_thresh``, ``free_thresh`` and ``mode`` (trinary, scale, raw).
Row 0 of :attr:`OccupancyMap.grid` is the *bottom* of the map (y grows
with the row index), unlike the image, whose first row is the top.

``--map testbed`` (:data:`TESTBED`) names the simulator's testbed hall, shipped
as an ordinary map_server map in ``shared/maps_data/`` (written by
``python -m sim_bridge.export_map testbed shared/maps_data``; a test checks the
shipped files still equal what the simulator's geometry gives).

Examples
--------
>>> import numpy as np
>>> m = OccupancyMap(np.zeros((4, 6), dtype=np.int8), resolution=0.5, origin_x=1.0, origin_y=2.0)
>>> m.world_to_cell(1.25, 2.75)
(1, 0)
>>> m.cell_to_world(1, 0)
(1.25, 2.75)
>>> load_testbed_map().grid.shape  # 15.4 m x 6.4 m at 0.05 m/cell
(128, 308)
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

FREE = 0
OCCUPIED = 100
UNKNOWN = -1

#: ``--map`` name of the simulator's testbed hall (its map file is :data:`TESTBED_MAP`).
TESTBED = "testbed"
#: Maps shipped inside the package (installed as package data).
MAPS_DATA = Path(__file__).with_name("maps_data")
TESTBED_MAP = MAPS_DATA / "testbed.yaml"


class MapError(ValueError):
    """A map file that is missing or malformed; the message names the file and field."""


@dataclass
class OccupancyMap:
    """An occupancy grid: ``grid[row, col]`` is FREE (0), OCCUPIED (100), UNKNOWN (−1),
    or 1–99 in ``scale`` mode. Row 0 is at ``origin_y``."""

    grid: np.ndarray  # int8 (rows, cols)
    resolution: float  # [m/cell]
    origin_x: float = 0.0  # [m] world x of the lower-left corner of cell (0, 0)
    origin_y: float = 0.0  # [m]
    origin_yaw: float = 0.0  # [rad] map_server allows it; we only support 0
    source: str = ""

    @property
    def rows(self) -> int:
        return int(self.grid.shape[0])

    @property
    def cols(self) -> int:
        return int(self.grid.shape[1])

    @property
    def width_m(self) -> float:
        return self.cols * self.resolution

    @property
    def height_m(self) -> float:
        return self.rows * self.resolution

    def world_to_cell(self, x: float, y: float) -> tuple[int, int]:
        """(row, col) of the cell containing world point (x, y) [m]; may be off the grid."""
        return (int(math.floor((y - self.origin_y) / self.resolution)),
                int(math.floor((x - self.origin_x) / self.resolution)))

    def cell_to_world(self, row: int, col: int) -> tuple[float, float]:
        """World (x, y) [m] of a cell's centre."""
        return self.origin_x + (col + 0.5) * self.resolution, self.origin_y + (row + 0.5) * self.resolution

    def in_bounds(self, row: int, col: int) -> bool:
        return 0 <= row < self.rows and 0 <= col < self.cols

    def occupied_mask(self, unknown_is_occupied: bool = True) -> np.ndarray:
        """Boolean mask of cells a robot must not enter."""
        mask = self.grid >= 50
        if unknown_is_occupied:
            mask |= self.grid == UNKNOWN
        return mask

    def is_free_world(self, x: float, y: float) -> bool:
        row, col = self.world_to_cell(x, y)
        return self.in_bounds(row, col) and int(self.grid[row, col]) == FREE


def _field(meta: dict, name: str, path: Path, kind, default=None):
    if name not in meta:
        if default is not None:
            return default
        raise MapError(f"{path}: missing field '{name}'")
    value = meta[name]
    try:
        return kind(value)
    except (TypeError, ValueError) as exc:
        raise MapError(f"{path}: field '{name}' has bad value {value!r}") from exc


def _read_image(path: Path) -> np.ndarray:
    import cv2

    if not path.is_file():
        raise MapError(f"{path}: image file not found")
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise MapError(f"{path}: not a readable image")
    if image.ndim == 3:
        # map_server averages colour channels; alpha is ignored here
        image = image[..., :3].mean(axis=2)
    return image.astype(np.float64)


def load_map(yaml_path: str | os.PathLike) -> OccupancyMap:
    """Load a ROS map_server map from its YAML file.

    Raises :class:`MapError` naming the file and field for any problem.
    """
    path = Path(yaml_path)
    if not path.is_file():
        raise MapError(f"{path}: map file not found")
    try:
        meta = yaml.safe_load(path.read_text())
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise MapError(f"{path}: not valid YAML ({exc.__class__.__name__})") from exc
    if not isinstance(meta, dict):
        raise MapError(f"{path}: expected a mapping of fields")

    image_name = _field(meta, "image", path, str)
    resolution = _field(meta, "resolution", path, float)
    if not (math.isfinite(resolution) and resolution > 0):
        raise MapError(f"{path}: field 'resolution' must be > 0")
    origin = meta.get("origin")
    if not (isinstance(origin, (list, tuple)) and len(origin) == 3):
        raise MapError(f"{path}: field 'origin' must be [x, y, yaw]")
    try:
        origin_x, origin_y, origin_yaw = (float(v) for v in origin)
    except (TypeError, ValueError) as exc:
        raise MapError(f"{path}: field 'origin' must be three numbers") from exc
    negate = _field(meta, "negate", path, int, default=0)
    occupied_thresh = _field(meta, "occupied_thresh", path, float)
    free_thresh = _field(meta, "free_thresh", path, float)
    if not 0.0 <= free_thresh < occupied_thresh <= 1.0:
        raise MapError(f"{path}: fields 'free_thresh' < 'occupied_thresh' must both lie in [0, 1]")
    mode = _field(meta, "mode", path, str, default="trinary")
    if mode not in ("trinary", "scale", "raw"):
        raise MapError(f"{path}: field 'mode' must be trinary, scale or raw, not {mode!r}")
    if negate not in (0, 1):
        raise MapError(f"{path}: field 'negate' must be 0 or 1")

    image_path = Path(image_name) if os.path.isabs(image_name) else path.parent / image_name
    pixels = _read_image(image_path)
    # Image row 0 is the top of the map; flip so grid row 0 is at origin_y.
    pixels = pixels[::-1]

    if mode == "raw":
        grid = np.clip(pixels, -1, 100)
        grid = np.where(pixels > 100, UNKNOWN, grid).astype(np.int8)
    else:
        max_value = 255.0 if pixels.max(initial=0) <= 255 else 65535.0
        occupancy = pixels / max_value if negate else (max_value - pixels) / max_value
        grid = np.full(pixels.shape, UNKNOWN, dtype=np.int8)
        grid[occupancy > occupied_thresh] = OCCUPIED
        grid[occupancy < free_thresh] = FREE
        if mode == "scale":
            between = (occupancy >= free_thresh) & (occupancy <= occupied_thresh)
            scaled = 99.0 * (occupancy - free_thresh) / (occupied_thresh - free_thresh)
            grid[between] = np.clip(np.rint(scaled[between]), 1, 99).astype(np.int8)
    return OccupancyMap(grid=grid, resolution=resolution, origin_x=origin_x, origin_y=origin_y,
                        origin_yaw=origin_yaw, source=str(path))


def load_testbed_map() -> OccupancyMap:
    """The simulator's testbed hall from the shipped :data:`TESTBED_MAP`; its ``source`` is "testbed"."""
    occupancy = load_map(TESTBED_MAP)
    occupancy.source = TESTBED
    return occupancy


def load_any_map(spec: str | os.PathLike) -> OccupancyMap:
    """A map_server YAML path, or ``testbed`` (:func:`load_testbed_map`). Raises :class:`MapError` naming the
    file and field."""
    return load_testbed_map() if str(spec) == TESTBED else load_map(spec)


#: map_saver's grey levels: free 254, occupied 0, unknown 205 (trinary, negate 0).
_PGM_LEVELS = {FREE: 254, OCCUPIED: 0, UNKNOWN: 205}


def save_map(occupancy: OccupancyMap, yaml_path: str | os.PathLike, comment: str = "") -> Path:
    """Write ``occupancy`` as a map_server map: ``<name>.yaml`` and a binary ``<name>.pgm`` beside it.

    Trinary only (every cell FREE, OCCUPIED or UNKNOWN), as ROS's map_saver
    writes it; :func:`load_map` reads it back cell for cell. The bytes depend
    only on the map (and ``comment``, written as ``#`` lines at the top of the
    YAML), so a regenerated file can be compared with a shipped one. Returns
    the YAML path.

    >>> import tempfile
    >>> grid = np.array([[0, 100, -1]], dtype=np.int8)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     back = load_map(save_map(OccupancyMap(grid, resolution=0.5, origin_x=-1.0), Path(d) / "m.yaml"))
    >>> back.grid.tolist(), back.origin_x
    ([[0, 100, -1]], -1.0)
    """
    yaml_path = Path(yaml_path)
    grid = np.asarray(occupancy.grid)
    if not np.isin(grid, list(_PGM_LEVELS)).all():
        raise ValueError(f"{yaml_path}: only trinary maps (cells 0, 100, -1) can be saved")
    pixels = np.full(grid.shape, _PGM_LEVELS[UNKNOWN], dtype=np.uint8)
    pixels[grid == FREE] = _PGM_LEVELS[FREE]
    pixels[grid == OCCUPIED] = _PGM_LEVELS[OCCUPIED]
    pixels = pixels[::-1]  # grid row 0 is the bottom of the map, image row 0 the top
    image_path = yaml_path.with_suffix(".pgm")
    header = f"P5\n{grid.shape[1]} {grid.shape[0]}\n255\n".encode("ascii")
    image_path.write_bytes(header + np.ascontiguousarray(pixels).tobytes())
    origin = ", ".join(repr(float(v)) for v in (occupancy.origin_x, occupancy.origin_y, occupancy.origin_yaw))
    lines = [f"# {line}" for line in comment.splitlines()] + [
        f"image: {image_path.name}",
        "mode: trinary",
        f"resolution: {float(occupancy.resolution)!r}",  # repr: the shortest text that reads back exactly
        f"origin: [{origin}]",
        "negate: 0",
        "occupied_thresh: 0.65",
        "free_thresh: 0.196",
    ]
    yaml_path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return yaml_path
