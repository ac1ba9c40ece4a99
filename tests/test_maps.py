"""OccupancyMap: map_server loading rules, saving, MovingAI, transforms, bad input."""

from __future__ import annotations

import io
import json
import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gpp_sim.cli import main
from gpp_sim.errors import MapError
from gpp_sim.map.grid import GridFrame
from gpp_sim.map.maps import OccupancyMap, parse_pgm, write_pgm


def write_map(tmp_path, img, *, name="m", fmt="pgm", **fields):
    doc = {"image": f"{name}.{fmt}", "resolution": 0.05, "origin": [-1.0, 2.0, 0.0],
           "negate": 0, "occupied_thresh": 0.65, "free_thresh": 0.196}
    doc.update(fields)
    img = np.asarray(img, dtype=np.uint8)
    if fmt == "pgm":
        write_pgm(tmp_path / doc["image"], img)
    else:
        import imageio.v3 as iio

        iio.imwrite(tmp_path / doc["image"], img)
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def reference_value(pixel, *, mode, negate, occ_t, free_t, alpha=255):
    """The map_server rule written out for one pixel value, as an oracle."""
    v = 255 - pixel if negate else pixel
    if mode == "raw":
        return int(np.int8(np.uint8(v)))
    p = (255 - v) / 255
    if p > occ_t:
        return 100
    if p < free_t:
        return 0
    if mode == "trinary" or alpha < 255:
        return -1
    return int(1 + round(98 * (p - free_t) / (occ_t - free_t)))


@pytest.mark.parametrize("mode", ["trinary", "scale", "raw"])
@pytest.mark.parametrize("negate", [0, 1])
def test_every_pixel_value_follows_map_server_rule(tmp_path, mode, negate):
    img = np.arange(256, dtype=np.uint8).reshape(16, 16)
    occ = OccupancyMap.load(write_map(tmp_path, img, mode=mode, negate=negate))
    got = occ.data[::-1]  # back to image row order
    for v in range(256):
        r, c = divmod(v, 16)
        assert got[r, c] == reference_value(v, mode=mode, negate=negate, occ_t=0.65, free_t=0.196), v


def test_rows_are_flipped_and_origin_is_lower_left(tmp_path):
    img = np.full((4, 6), 254, np.uint8)
    img[0, 0] = 0  # top-left pixel of the image
    occ = OccupancyMap.load(write_map(tmp_path, img))
    assert occ.data.shape == (4, 6)
    assert occ.data[3, 0] == 100 and occ.data.sum() == 100
    # the occupied cell's centre: top row, first column
    assert occ.cell_to_world(3, 0) == pytest.approx((-1.0 + 0.025, 2.0 + 3 * 0.05 + 0.025))
    assert occ.world_to_cell(-0.99, 2.19) == (3, 0)


def test_ascii_pgm_and_png_load_like_binary_pgm(tmp_path):
    rng = np.random.default_rng(0)
    img = rng.choice(np.array([0, 205, 254, 120, 60], np.uint8), size=(9, 7))
    a = OccupancyMap.load(write_map(tmp_path, img, name="a"))
    text = "P2\n# comment\n7 9\n255\n" + "\n".join(" ".join(map(str, row)) for row in img) + "\n"
    (tmp_path / "b.pgm").write_text(text)
    (tmp_path / "b.yaml").write_text(yaml.safe_dump({"image": "b.pgm", "resolution": 0.05, "origin": [-1.0, 2.0, 0.0]}))
    b = OccupancyMap.load(tmp_path / "b.yaml")
    c = OccupancyMap.load(write_map(tmp_path, img, name="c", fmt="png"))
    np.testing.assert_array_equal(a.data, b.data)
    np.testing.assert_array_equal(a.data, c.data)


def test_rgb_png_uses_channel_mean_and_alpha_makes_unknown_in_scale_mode(tmp_path):
    rgba = np.zeros((1, 4, 4), np.uint8)
    rgba[0, 0] = (254, 254, 254, 255)      # free
    rgba[0, 1] = (0, 30, 0, 255)           # mean 10 -> occupied
    rgba[0, 2] = (150, 150, 150, 255)      # mid grey, opaque -> scale value
    rgba[0, 3] = (150, 150, 150, 0)        # mid grey, transparent -> unknown
    occ = OccupancyMap.load(write_map(tmp_path, rgba, fmt="png", mode="scale"))
    p = (255 - 150) / 255
    assert occ.data[0].tolist() == [0, 100, int(1 + round(98 * (p - 0.196) / (0.65 - 0.196))), -1]


def test_image_path_is_relative_to_the_yaml(tmp_path, monkeypatch):
    sub = tmp_path / "deep"
    sub.mkdir()
    path = write_map(sub, np.full((2, 2), 254, np.uint8))
    monkeypatch.chdir(tmp_path)
    assert OccupancyMap.load(path).fractions()["free"] == 1.0


def test_ros_maps_reproduce_published_fractions(extmaps, capsys):
    stats = json.loads((extmaps / "stats.json").read_text())["ros"]
    assert len(stats) >= 4
    for row in stats:
        assert main(["info", "--map", str(extmaps / row["yaml"]), "--json"]) == 0
        info = json.loads(capsys.readouterr().out)
        assert (info["width"], info["height"]) == (row["width"], row["height"])
        assert info["resolution"] == pytest.approx(row["resolution"])
        assert info["origin"] == pytest.approx(row["origin"])
        for key in ("free", "occupied", "unknown"):
            assert abs(info[key] - row[key]) <= 1e-4, (row["yaml"], key)


def test_save_writes_what_map_server_loads_back(tmp_path, extmaps):
    occ = OccupancyMap.load(extmaps / "ros" / "willow_2010" / "willow-2010-02-18-0.10.yaml")
    back = OccupancyMap.load(occ.save(tmp_path / "w.yaml"))
    np.testing.assert_array_equal(back.data, occ.data)
    assert back.frame == occ.frame
    raw = (tmp_path / "w.pgm").read_bytes()
    assert raw.startswith(b"P5") and set(np.unique(parse_pgm(raw, "w"))) <= {0.0, 205.0, 254.0}


def test_movingai_map_orientation_and_terrain(tmp_path):
    text = "type octile\nheight 3\nwidth 4\nmap\n@.G.\n.TS.\nW..O\n"
    (tmp_path / "t.map").write_text(text)
    occ = OccupancyMap.load(tmp_path / "t.map")
    assert occ.data[::-1].tolist() == [[100, 0, 0, 0], [0, 100, 0, 0], [100, 0, 0, 100]]
    assert occ.resolution == 1.0 and occ.origin == (0.0, 0.0, 0.0)
    assert OccupancyMap.load(tmp_path / "t.map", resolution=0.5).resolution == 0.5


def test_movingai_real_map_passable_fraction(extmaps):
    rows = json.loads((extmaps / "stats.json").read_text())["movingai"]
    for row in rows:
        name = row.get("map") or row.get("file")
        occ = OccupancyMap.load(extmaps / "movingai" / name)
        assert occ.fractions()["free"] == pytest.approx(row["passable"], abs=1e-4), name


BAD_YAML = [
    ("resolution: 0.05\norigin: [0, 0, 0]\n", "image"),
    ("image: m.pgm\norigin: [0, 0, 0]\n", "resolution"),
    ("image: m.pgm\nresolution: 0\norigin: [0, 0, 0]\n", "resolution"),
    ("image: m.pgm\nresolution: -1\norigin: [0, 0, 0]\n", "resolution"),
    ("image: m.pgm\nresolution: abc\norigin: [0, 0, 0]\n", "resolution"),
    ("image: m.pgm\nresolution: 0.05\n", "origin"),
    ("image: m.pgm\nresolution: 0.05\norigin: [0, 0]\n", "origin"),
    ("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0.5]\n", "yaw"),
    ("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nmode: fancy\n", "mode"),
    ("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nfree_thresh: 1.5\n", "thresholds"),
    ("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nfree_thresh: 0.7\n", "free_thresh"),
    ("image: missing.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n", "not found"),
    ("image: [m.pgm\n", "YAML"),
    ("- just\n- a list\n", "mapping"),
]


@pytest.mark.parametrize("text,word", BAD_YAML)
def test_bad_yaml_raises_map_error_naming_file_and_field(tmp_path, text, word):
    write_pgm(tmp_path / "m.pgm", np.zeros((2, 2), np.uint8))
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(MapError) as err:
        OccupancyMap.load(path)
    assert str(path) in str(err.value) or "missing.pgm" in str(err.value)
    assert word in str(err.value)


@pytest.mark.parametrize("content", [b"", b"P5\n10 10\n255\n\x00\x00", b"P5 2 2", b"\x89PNG\r\n\x1a\nbroken", b"hello"])
def test_truncated_or_non_image_raises_map_error(tmp_path, content):
    (tmp_path / "m.pgm").write_bytes(content)
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    with pytest.raises(MapError, match="m.pgm"):
        OccupancyMap.load(tmp_path / "m.yaml")


def test_cli_bad_map_prints_one_line_and_exits_2(tmp_path, capsys):
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: -3\norigin: [0, 0, 0]\n")
    assert main(["info", "--map", str(tmp_path / "m.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "resolution" in err and "Traceback" not in err


# ---------------------------------------------------------------- properties
grids = st.integers(1, 12).flatmap(lambda h: st.integers(1, 12).flatmap(
    lambda w: st.lists(st.sampled_from([-1, 0, 100, 1, 57, 99]), min_size=h * w, max_size=h * w).map(
        lambda v: np.array(v, np.int8).reshape(h, w))))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=grids, res=st.floats(0.01, 2.0), ox=st.floats(-100, 100), oy=st.floats(-100, 100))
def test_save_load_round_trip_is_identity(tmp_path, data, res, ox, oy):
    occ = OccupancyMap.from_array(data, resolution=res, origin=(ox, oy))
    back = OccupancyMap.load(occ.save(tmp_path / "rt.yaml"))
    np.testing.assert_array_equal(back.data, data)
    assert back.resolution == res and back.origin[:2] == (ox, oy)


@given(res=st.floats(0.01, 1.0), ox=st.floats(-50, 50), oy=st.floats(-50, 50),
       row=st.integers(0, 999), col=st.integers(0, 999))
def test_cell_to_world_to_cell_is_identity_and_within_half_cell(res, ox, oy, row, col):
    f = GridFrame(1000, 1000, res, ox, oy)
    x, y = f.cell_to_world(row, col)
    assert f.world_to_cell(x, y) == (row, col)
    assert abs(x - (ox + col * res)) <= res and abs(y - (oy + row * res)) <= res


@given(res=st.floats(0.01, 1.0), x=st.floats(-50, 50), y=st.floats(-50, 50))
def test_world_to_cell_to_world_within_half_cell(res, x, y):
    f = GridFrame(10, 10, res, -3.0, 4.0)
    row, col = f.world_to_cell(x, y)
    cx, cy = f.cell_to_world(row, col)
    assert abs(cx - x) <= res / 2 * (1 + 1e-9) and abs(cy - y) <= res / 2 * (1 + 1e-9)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(blob=st.binary(max_size=300), magic=st.sampled_from([b"", b"P5", b"P2", b"P5\n3 3\n255\n", b"\x89PNG\r\n\x1a\n"]))
def test_random_bytes_never_crash_with_anything_but_map_error(tmp_path, blob, magic):
    (tmp_path / "r.pgm").write_bytes(magic + blob)
    (tmp_path / "r.yaml").write_text("image: r.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    try:
        OccupancyMap.load(tmp_path / "r.yaml")
    except MapError:
        pass


yaml_values = st.recursive(st.none() | st.booleans() | st.integers() | st.floats(allow_nan=True) | st.text(max_size=8),
                           lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4),
                           max_leaves=10)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(doc=st.dictionaries(st.sampled_from(["image", "resolution", "origin", "mode", "negate", "occupied_thresh",
                                            "free_thresh", "other"]), yaml_values, max_size=8),
       text=st.text(max_size=60))
def test_random_yaml_never_crashes_with_anything_but_map_error(tmp_path, doc, text):
    write_pgm(tmp_path / "ok.pgm", np.zeros((2, 2), np.uint8))
    for i, body in enumerate((yaml.safe_dump(doc), text)):
        path = tmp_path / f"y{i}.yaml"
        path.write_text(body)
        try:
            OccupancyMap.load(path)
        except MapError:
            pass


def test_movingai_bad_input(tmp_path):
    cases = {"a.map": "type octile\nheight 2\nwidth 2\nmap\n..\n", "b.map": "type octile\nheight 1\nwidth 2\nmap\n.X\n",
             "c.map": "type octile\nwidth 2\nmap\n..\n", "d.map": "garbage line here\n"}
    for name, text in cases.items():
        (tmp_path / name).write_text(text)
        with pytest.raises(MapError, match=name):
            OccupancyMap.load(tmp_path / name)


def _pillow_pgm(raw: bytes) -> np.ndarray:
    from PIL import Image

    with Image.open(io.BytesIO(raw)) as img:
        img.load()
        return np.asarray(img).astype(np.float64)


pgm_space = st.sampled_from([b" ", b"\n", b"\t", b"\r\n", b"  ", b"\n# a comment\n", b" #\n", b" # x y\r\n\n"])


@settings(max_examples=120, deadline=None)
@given(h=st.integers(1, 9), w=st.integers(1, 9), seps=st.lists(pgm_space, min_size=3, max_size=3),
       last=st.sampled_from([b" ", b"\n", b"\t", b"\r"]), seed=st.integers(0, 2**16), extra=st.sampled_from([b"", b"\x00"]))
def test_numpy_p5_reading_equals_pillow(h, w, seps, last, seed, extra):
    """The numpy fast path for 8-bit P5 gives Pillow's pixels (comments and any whitespace in the
    header); files it does not take (trailing bytes) go to Pillow as before."""
    from gpp_sim.map.maps import _plain_p5

    pixels = np.random.default_rng(seed).integers(0, 256, (h, w), dtype=np.uint8)
    raw = (b"P5" + seps[0] + str(w).encode() + seps[1] + str(h).encode() + seps[2] + b"255" + last
           + pixels.tobytes() + extra)
    assert (_plain_p5(raw) is not None) == (extra == b"")
    np.testing.assert_array_equal(parse_pgm(raw, "r"), _pillow_pgm(raw))
    np.testing.assert_array_equal(parse_pgm(raw, "r"), pixels.astype(np.float64))


@settings(max_examples=150, deadline=None)
@given(blob=st.binary(max_size=60), magic=st.sampled_from([b"P5", b"P5 2 2 255 ", b"P5\n1 1\n255\n", b"P5\n3 1 255\n",
                                                           b"P5 1 1#c\n", b"P5 2#\r1 2", b"P5 1 1 2#\n55\n"]))
def test_numpy_p5_reading_takes_only_what_pillow_reads_alike(blob, magic):
    """Quirky headers (a comment inside a token continues it, as Pillow reads it) decode alike."""
    from gpp_sim.map.maps import _plain_p5

    raw = magic + blob
    if _plain_p5(raw) is not None:
        np.testing.assert_array_equal(parse_pgm(raw, "r"), _pillow_pgm(raw))
