"""The offline map layer: Natural Earth 1:50m coastlines and borders
(public domain), shipped as ``data/world-50m.json`` (built by
``tools/vendor_assets.sh``), for plots and the launch page."""

from __future__ import annotations

import functools
import json
from pathlib import Path

import numpy as np

WORLD_PATH = Path(__file__).resolve().parent / "data" / "world-50m.json"


@functools.lru_cache(maxsize=1)
def world_lines() -> tuple[np.ndarray, ...]:
    """Every coastline and border arc as an (n, 2) array of (longitude, latitude) [deg]."""
    doc = json.loads(WORLD_PATH.read_text())
    return tuple(np.asarray(line, dtype=float) for line in doc["geometry"]["coordinates"])


def lines_within(west_deg: float, south_deg: float, east_deg: float, north_deg: float) -> list[np.ndarray]:
    """The arcs with a point inside the box (whole arcs: a plot clips them)."""
    out = []
    for line in world_lines():
        lon, lat = line[:, 0], line[:, 1]
        if ((lon >= west_deg) & (lon <= east_deg) & (lat >= south_deg) & (lat <= north_deg)).any():
            out.append(line)
    return out
