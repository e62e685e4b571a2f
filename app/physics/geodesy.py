"""The one geodesic: WGS-84 by pyproj (Karney 2013, "Algorithms for
geodesics"). Tracks are placed on it (simulate: the tangent-plane offsets as
an azimuthal-equidistant projection about the launch site), so a body's
``horizontal_distance_m``, the metrics' distances and anything measured with
:func:`distance_bearing` agree."""

from __future__ import annotations

from pyproj import Geod

WGS84 = Geod(ellps="WGS84")


def distance_bearing(lat1_deg: float, lon1_deg: float, lat2_deg: float, lon2_deg: float) -> tuple[float, float]:
    """Geodesic distance [m] and initial azimuth [deg from north, 0-360) from point 1 to point 2."""
    azimuth, _, distance = WGS84.inv(lon1_deg, lat1_deg, lon2_deg, lat2_deg)
    return float(distance), float(azimuth) % 360.0
