"""Trajectory exports with what GIS tools and Google Earth expect: an
ensemble's GeoJSON and KML carry its dispersion ellipses and its members'
landing points; the routes hand the plot and exports what they need."""

import xml.etree.ElementTree as ET

import pytest
from fastapi.testclient import TestClient

from app.api.routes.soundings import EXAMPLE_SOUNDING
from app.export.kml import kml_text
from app.export.tables import DISPERSION_KIND, MEMBER_POINT_KIND, geojson
from app.service import jobs
from tests.test_plot import ensemble_summary, latex_flight

NS = {"k": "http://www.opengis.net/kml/2.2", "gx": "http://www.google.com/kml/ext/2.2"}


def _ensemble():
    tables, events = latex_flight()
    return tables, events, ensemble_summary((events[-1]["latitude_deg"], events[-1]["longitude_deg"]), nogo={2})


def test_geojson_of_an_ensemble_has_its_ellipses_and_member_points():
    tables, events, summary = _ensemble()
    features = geojson(tables, events, summary)["features"]
    ellipses = [f for f in features if f["properties"].get("kind") == DISPERSION_KIND]
    points = [f for f in features if f["properties"].get("kind") == MEMBER_POINT_KIND]
    assert [f["properties"]["sigma"] for f in ellipses] == [1, 2]
    assert all(f["geometry"]["type"] == "Polygon" for f in ellipses)
    ring = ellipses[0]["geometry"]["coordinates"][0]
    assert ring[0] == ring[-1] and len(ring) > 10  # a closed ring
    assert ellipses[1]["properties"]["point"] == "landing:payload" and ellipses[1]["properties"]["semi_major_m"] > 0
    assert len(points) == 20 and all(f["geometry"]["type"] == "Point" for f in points)
    assert {f["properties"]["verdict"] for f in points} == {"GO", "NO-GO"}
    assert points[2]["properties"] == {
        "kind": MEMBER_POINT_KIND,
        "member": 2,
        "verdict": "NO-GO",
        "point": "landing:payload",
    }
    # the flight's own features are still there, first
    assert features[0]["geometry"]["type"] == "LineString" and {"burst", "landing"} <= {
        f["properties"].get("kind") for f in features
    }
    assert summary["dispersion"]["features"][0]["properties"].get("kind") is None  # the summary is not changed


def test_geojson_of_a_flight_has_no_ensemble_features():
    tables, events = latex_flight()
    kinds = {f["properties"].get("kind") for f in geojson(tables, events)["features"]}
    assert not kinds & {DISPERSION_KIND, MEMBER_POINT_KIND}


def test_kml_of_an_ensemble_parses_and_has_ellipse_and_member_placemarks():
    tables, events, summary = _ensemble()
    root = ET.fromstring(kml_text(tables, events, "totex <ensemble>", summary))
    assert root.find("k:Document/k:name", NS).text == "totex <ensemble>"
    folders = {f.find("k:name", NS).text: f for f in root.findall(".//k:Folder", NS)}
    assert set(folders) == {"Dispersion ellipses (20 members)", "Member landing and float points"}
    ellipses = folders["Dispersion ellipses (20 members)"].findall("k:Placemark", NS)
    assert [p.find("k:name", NS).text.split(" ")[1] for p in ellipses] == ["1σ", "2σ"]
    ring = ellipses[1].find("k:Polygon/k:outerBoundaryIs/k:LinearRing/k:coordinates", NS).text.split()
    lon, lat, _ = map(float, ring[0].split(","))
    assert len(ring) > 10 and ring[0] == ring[-1] and 51 < lat < 54 and 0 < lon < 3
    members = folders["Member landing and float points"].findall("k:Placemark", NS)
    assert len(members) == 20 and all(p.find("k:Point/k:coordinates", NS) is not None for p in members)
    assert members[2].find("k:name", NS).text == "member 2 landing:payload NO-GO"
    assert members[2].find("k:styleUrl", NS).text == "#member-nogo"
    styles = {s.get("id") for s in root.findall("k:Document/k:Style", NS)}
    assert {"ellipse-1", "ellipse-2", "member-go", "member-nogo"} <= styles
    # the flight's timed track and time-stamped events stay
    assert root.findall(".//gx:Track", NS) and root.findall(".//k:TimeStamp/k:when", NS)


def test_kml_of_a_flight_is_as_before():
    tables, events = latex_flight()
    root = ET.fromstring(kml_text(tables, events))
    assert not root.findall(".//k:Folder", NS) and not root.findall(".//k:Style", NS)
    assert root.findall(".//gx:Track", NS)


@pytest.fixture()
def api(tmp_path):
    from app.api.main import create_app
    from app.settings import Settings
    from app.store.db import make_engine, make_sessionmaker
    from app.store.migrate import upgrade

    url = f"sqlite:///{tmp_path}/exports.db"
    upgrade(url)
    client = TestClient(create_app(Settings(database_url=url)))
    factory = make_sessionmaker(make_engine(url))

    def work():
        while jobs.work_one(factory, "test-worker", 60, 3) is not None:
            pass

    return client, work


def test_the_routes_hand_verdict_ensemble_and_sounding_to_plot_and_exports(api, monkeypatch):
    from app.api.routes import simulations as routes

    client, work = api
    sounding = client.post("/v1/soundings", content=EXAMPLE_SOUNDING, headers={"content-type": "text/csv"}).json()
    flight = client.post(
        "/v1/simulations",
        json={"scenario": "weather-balloon-totex-1200", "thermal": False, "sounding_id": sounding["id"]},
    ).json()
    ensemble = client.post(
        "/v1/simulations",
        json={"scenario": "weather-balloon-totex-1200", "thermal": False, "ensemble": {"members": 5, "seed": 1}},
    ).json()
    work()
    calls = []
    real_plot = routes.plot_png
    monkeypatch.setattr(routes, "plot_png", lambda *a, **kw: calls.append(kw) or real_plot(*a, **kw))

    r = client.get(f"/v1/simulations/{flight['id']}/plot.png")
    assert r.status_code == 200 and r.content[:4] == b"\x89PNG"
    assert calls[-1]["verdict"]["verdict"] in ("GO", "NO-GO") and calls[-1]["ensemble"] is None
    assert calls[-1]["sounding"]["station"] == "EXAMPLE"
    assert calls[-1]["sounding"]["observed_at"].strftime("%Y-%m-%d %H:%M") == "2025-06-01 12:00"

    r = client.get(f"/v1/simulations/{ensemble['id']}/plot.png")
    assert r.status_code == 200 and calls[-1]["ensemble"]["members"] == 5 and calls[-1]["sounding"] is None

    gj = client.get(f"/v1/simulations/{ensemble['id']}/trajectory", params={"format": "geojson"}).json()
    kinds = [f["properties"].get("kind") for f in gj["features"]]
    assert kinds.count(DISPERSION_KIND) == 2 and kinds.count(MEMBER_POINT_KIND) == 5
    kml = client.get(f"/v1/simulations/{ensemble['id']}/trajectory", params={"format": "kml"}).text
    assert len(ET.fromstring(kml).findall(".//k:Folder", NS)) == 2
    flight_gj = client.get(f"/v1/simulations/{flight['id']}/trajectory", params={"format": "geojson"}).json()
    assert DISPERSION_KIND not in {f["properties"].get("kind") for f in flight_gj["features"]}
