"""The offline map layer (Natural Earth 1:50m via world-atlas@2)."""

import numpy as np

from app.export.world import lines_within, world_lines


def test_the_layer_covers_the_world_in_degrees():
    lines = world_lines()
    points = np.concatenate(lines)
    assert len(lines) > 1000 and len(points) > 50_000  # 1:50m, not 1:110m
    assert points[:, 0].min() >= -180 and points[:, 0].max() <= 180
    assert points[:, 1].min() >= -90 and points[:, 1].max() <= 84


def test_cornwall_has_its_coast_where_the_map_says():
    # Camborne (50.218 N, 5.327 W), the radiosonde station of the validation
    # soundings, lies ~4 km from the north Cornish coast.
    near = lines_within(-5.6, 50.0, -5.0, 50.4)
    points = np.concatenate(near)
    dist_km = np.hypot((points[:, 0] + 5.327) * 111.2 * np.cos(np.radians(50.218)), (points[:, 1] - 50.218) * 111.2)
    assert 1.0 < dist_km.min() < 8.0
