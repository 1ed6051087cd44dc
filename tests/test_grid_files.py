"""Round trips through .npz, nav_msgs/OccupancyGrid and the ROS map_server pair."""

from __future__ import annotations

import io
import struct
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

import sogm


@pytest.fixture
def mapped(rng: np.random.Generator) -> sogm.SemanticGrid:
    g = sogm.SemanticGrid(37, 23, 0.05, origin=(-0.4, 1.25), layers=["corner", "obstacle"])
    for _ in range(5):
        origin = rng.uniform([-0.3, 1.3], [1.3, 2.3])
        ends = rng.uniform([-0.6, 1.0], [1.6, 2.6], size=(60, 2))
        hits = rng.random(60) < 0.7
        g.integrate_scan(origin, ends, hits, {"corner": (-0.1, 0.3), "obstacle": (-0.4, 0.85)})
    return g


def test_npz_round_trip_is_bit_exact(mapped: sogm.SemanticGrid, tmp_path: Path) -> None:
    path = tmp_path / "grid.npz"
    mapped.save(path)
    back = sogm.SemanticGrid.load(path)
    assert back == mapped
    assert back.layers == mapped.layers
    assert back.origin == mapped.origin and back.resolution == mapped.resolution
    np.testing.assert_array_equal(back.log_odds.view(np.uint32), mapped.log_odds.view(np.uint32))
    np.testing.assert_array_equal(back.counts, mapped.counts)


def test_pickle_copy_and_bytes_round_trips_are_bit_exact(mapped: sogm.SemanticGrid) -> None:
    import copy
    import io
    import pickle

    data = mapped.to_bytes()
    assert sogm.SemanticGrid.from_bytes(data) == mapped
    with np.load(io.BytesIO(data), allow_pickle=False) as npz:
        np.testing.assert_array_equal(npz["log_odds"], mapped.log_odds)
    back = pickle.loads(pickle.dumps(mapped))
    assert back == mapped
    np.testing.assert_array_equal(back.counts, mapped.counts)
    for twin in (copy.copy(mapped), copy.deepcopy(mapped)):
        assert twin == mapped
        twin.add_log_odds(0, 0, "obstacle", 1.0)  # the copy is independent
        assert twin != mapped
    with pytest.raises(sogm.SogmError):
        sogm.SemanticGrid.from_bytes(data[: len(data) // 2])
    with pytest.raises(sogm.SogmError):
        sogm.SemanticGrid.from_bytes(b"not a grid")
    model = sogm.InverseSensorModel.from_probabilities(0.4, 0.7)
    assert pickle.loads(pickle.dumps(model)) == model
    assert copy.deepcopy(model) == model
    with pytest.raises(TypeError, match="data: expected bytes, got str"):
        sogm.SemanticGrid.from_bytes("not bytes")  # type: ignore[arg-type]


def test_npz_is_self_describing_numpy_without_pickle(
    mapped: sogm.SemanticGrid, tmp_path: Path
) -> None:
    path = tmp_path / "grid.npz"
    mapped.save(path)
    with np.load(path, allow_pickle=False) as f:
        assert int(f["sogm_format_version"]) == sogm.GRID_FORMAT_VERSION
        np.testing.assert_array_equal(f["log_odds"], mapped.log_odds)
        np.testing.assert_array_equal(f["counts"], mapped.counts)
        assert list(f["layer_names"]) == ["corner", "obstacle"]
        np.testing.assert_array_equal(f["clamp"], mapped.clamp)
        assert float(f["resolution"]) == 0.05
        np.testing.assert_array_equal(f["origin"], [-0.4, 1.25])
        members = {k: f[k] for k in f.files}
    # numpy can write a file sogm reads, compressed or not.
    other = tmp_path / "numpy.npz"
    np.savez_compressed(other, **members)
    assert sogm.SemanticGrid.load(other) == mapped


def test_truncated_foreign_and_newer_files_are_refused(
    mapped: sogm.SemanticGrid, tmp_path: Path
) -> None:
    path = tmp_path / "grid.npz"
    mapped.save(path)
    data = path.read_bytes()
    (tmp_path / "cut.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(sogm.FileFormatError):
        sogm.SemanticGrid.load(tmp_path / "cut.npz")
    (tmp_path / "text.npz").write_text("hello")
    with pytest.raises(sogm.FileFormatError, match="zip"):
        sogm.SemanticGrid.load(tmp_path / "text.npz")
    np.savez(tmp_path / "foreign.npz", a=np.zeros(3))
    with pytest.raises(sogm.FileFormatError, match=r"sogm_format_version"):
        sogm.SemanticGrid.load(tmp_path / "foreign.npz")
    with np.load(path) as f:
        members = {k: f[k] for k in f.files}
    newer = dict(members, sogm_format_version=np.uint32(sogm.GRID_FORMAT_VERSION + 1))
    np.savez(tmp_path / "newer.npz", **newer)
    with pytest.raises(sogm.UnsupportedVersionError, match=r"version 2"):
        sogm.SemanticGrid.load(tmp_path / "newer.npz")
    wrong = dict(members, counts=members["counts"][:, :5])
    np.savez(tmp_path / "wrong.npz", **wrong)
    with pytest.raises(sogm.FileFormatError, match="counts"):
        sogm.SemanticGrid.load(tmp_path / "wrong.npz")
    bad = dict(members, log_odds=np.full_like(members["log_odds"], np.nan))
    np.savez(tmp_path / "nan.npz", **bad)
    with pytest.raises(sogm.InvalidArgumentError, match="log_odds"):
        sogm.SemanticGrid.load(tmp_path / "nan.npz")
    with pytest.raises(FileNotFoundError, match=r"missing\.npz"):
        sogm.SemanticGrid.load(tmp_path / "missing.npz")


def test_a_header_asking_for_a_trillion_cells_is_refused_before_allocation(
    mapped: sogm.SemanticGrid, tmp_path: Path
) -> None:
    path = tmp_path / "grid.npz"
    mapped.save(path)
    src = zipfile.ZipFile(path)
    huge = tmp_path / "huge.npz"
    with zipfile.ZipFile(huge, "w") as dst:
        for name in src.namelist():
            data = src.read(name)
            if name == "log_odds.npy":
                data = data.replace(b"(23, 37, 2)", b"(1000000, 1000000, 2)")
            dst.writestr(name, data)
    with pytest.raises(sogm.SogmError, match=r"larger than the limit|holds"):
        sogm.SemanticGrid.load(huge)


def lie_about_member_size(archive: bytes, name: str, claimed: int) -> bytes:
    """Patch the uncompressed size of member `name` in its local header and directory entry."""
    out = bytearray(archive)
    encoded = name.encode()
    patched = 0
    for at in range(len(out) - 46):
        if out[at : at + 4] == b"PK\x03\x04" and out[at + 30 :].startswith(encoded):
            field = at + 22
        elif out[at : at + 4] == b"PK\x01\x02" and out[at + 46 :].startswith(encoded):
            field = at + 24
        else:
            continue
        out[field : field + 4] = struct.pack("<I", claimed)
        patched += 1
    assert patched == 2
    return bytes(out)


PEAK_RSS_OF_A_LOAD = """
import resource, sys
import sogm
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
try:
    sogm.SemanticGrid.load(sys.argv[1])
    print("loaded")
except sogm.FileFormatError as e:
    print("refused:", e)
print((resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) // 1024)
"""


def test_a_small_file_claiming_a_gigabyte_is_refused_without_using_it(tmp_path: Path) -> None:
    # Found by fuzzing: the directory of a 2 KB file may claim a member of 1 GiB whose
    # header agrees; reading must not allocate what the bytes cannot hold.
    header = b"{'descr': '<f4', 'fortran_order': False, 'shape': (16384, 16384, 1), }"
    header += b" " * ((64 - (10 + len(header) + 1) % 64) % 64) + b"\n"
    npy = b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header
    small = sogm.SemanticGrid(1, 1, 0.05, layers=["obstacle"])
    small.save(tmp_path / "small.npz")
    buffer = io.BytesIO()
    with zipfile.ZipFile(tmp_path / "small.npz") as src, zipfile.ZipFile(buffer, "w") as dst:
        for name in src.namelist():
            data = npy + bytes(8192) if name == "log_odds.npy" else src.read(name)
            dst.writestr(name, data, compress_type=zipfile.ZIP_DEFLATED)
    liar = lie_about_member_size(buffer.getvalue(), "log_odds.npy", len(npy) + 16384**2 * 4)
    assert len(liar) < 4096
    (tmp_path / "liar.npz").write_bytes(liar)
    run = subprocess.run(
        [sys.executable, "-c", PEAK_RSS_OF_A_LOAD, str(tmp_path / "liar.npz")],
        capture_output=True,
        text=True,
        check=True,
    )
    message, peak_growth_mib = run.stdout.splitlines()
    assert message.startswith("refused:") and "claims 1073741952 bytes" in message
    assert int(peak_growth_mib) < 64, f"the refused load grew the process by {peak_growth_mib} MiB"


def test_an_ascii_pgm_asking_for_more_pixels_than_its_bytes_is_refused(tmp_path: Path) -> None:
    # Found by fuzzing: 20 bytes asking for a billion pixels allocated a gigabyte first.
    (tmp_path / "m.pgm").write_bytes(b"P2\n3 344444448\n2\n5 0")
    (tmp_path / "m.yaml").write_text(
        "image: m.pgm\nresolution: 0.5\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    with pytest.raises(sogm.FileFormatError, match=r"need at least 2066666688 bytes"):
        sogm.SemanticGrid.from_map_server(tmp_path / "m.yaml")


def test_occupancy_grid_follows_nav_msgs(mapped: sogm.SemanticGrid) -> None:
    data, info = mapped.to_occupancy_grid("obstacle")
    assert data.dtype == np.int8 and data.shape == (37 * 23,)
    assert info == {"width": 37, "height": 23, "resolution": 0.05, "origin": (-0.4, 1.25, 0.0)}
    k = mapped.layer_index("obstacle")
    p = mapped.probabilities()[..., k]
    seen = mapped.counts[..., k] > 0
    expected = np.where(seen, np.round(100 * p), -1).astype(np.int8).ravel()
    np.testing.assert_array_equal(data, expected)
    # Row-major from the origin cell: data[iy * width + ix] is cell (ix, iy).
    assert data[2 * 37 + 5] == expected.reshape(23, 37)[2, 5]


def test_occupancy_grid_data_come_back_as_a_prior(mapped: sogm.SemanticGrid) -> None:
    data, info = mapped.to_occupancy_grid("obstacle")
    back = sogm.SemanticGrid.from_occupancy_grid(data, info, layers=["corner", "obstacle"])
    assert back.width == 37 and back.height == 23
    assert back.origin == (-0.4, 1.25) and back.resolution == 0.05
    k = back.layer_index("obstacle")
    known = data.reshape(23, 37) >= 0
    np.testing.assert_array_equal(back.counts[..., k] > 0, known)
    # Within the quantisation of 0..100, and round-tripping the data exactly.
    p_in, p_out = mapped.probabilities()[..., k], back.probabilities()[..., k]
    assert np.all(np.abs(p_in - p_out)[known] <= 0.005 + 1e-6)
    np.testing.assert_array_equal(back.to_occupancy_grid("obstacle")[0], data)
    # (H, W) data and a (x, y) origin work too; the other layer stays unobserved.
    again = sogm.SemanticGrid.from_occupancy_grid(
        data.reshape(23, 37), {**info, "origin": (-0.4, 1.25)}
    )
    assert np.all(again.counts[..., again.layer_index("corner")] == 0)
    grid = sogm.SemanticGrid(37, 23, 0.05, origin=(-0.4, 1.25))
    grid.set_prior_from_occupancy_grid("obstacle", data)
    np.testing.assert_array_equal(grid.to_occupancy_grid("obstacle")[0], data)


@pytest.mark.parametrize(
    ("data", "info", "match"),
    [
        ([0] * 5, {}, "width"),
        ([0] * 6, {"width": 3, "height": 2, "resolution": 0.1, "origin": (0, 0, 0.5)}, "axis"),
        ([0] * 5, {"width": 3, "height": 2, "resolution": 0.1, "origin": (0, 0)}, r"\(6,\)"),
        ([101] * 6, {"width": 3, "height": 2, "resolution": 0.1, "origin": (0, 0)}, "101"),
        ([-2] * 6, {"width": 3, "height": 2, "resolution": 0.1, "origin": (0, 0)}, "-2"),
        ([0] * 6, {"width": 3, "height": 2, "resolution": -1.0, "origin": (0, 0)}, "resolution"),
    ],
)
def test_bad_occupancy_grids_are_refused(data, info, match) -> None:
    with pytest.raises(sogm.InvalidArgumentError, match=match):
        sogm.SemanticGrid.from_occupancy_grid(np.array(data, dtype=np.int8), info)
    grid = sogm.SemanticGrid(3, 2, 0.1)
    if "width" in info and info["resolution"] > 0 and len(info["origin"]) == 2:
        with pytest.raises(sogm.InvalidArgumentError, match=match):
            grid.set_prior_from_occupancy_grid("obstacle", np.array(data, dtype=np.int8))
        assert np.all(grid.counts == 0)  # left as it was


def read_pgm(path: Path) -> np.ndarray:
    raw = path.read_bytes()
    tokens = []
    pos = 0
    while len(tokens) < 4:
        while raw[pos : pos + 1].isspace():
            pos += 1
        if raw[pos : pos + 1] == b"#":
            pos = raw.index(b"\n", pos)
            continue
        end = pos
        while not raw[end : end + 1].isspace():
            end += 1
        tokens.append(raw[pos:end])
        pos = end
    magic, w, h, maxval = tokens[0], int(tokens[1]), int(tokens[2]), int(tokens[3])
    assert magic == b"P5" and maxval == 255
    return np.frombuffer(raw[pos + 1 :], dtype=np.uint8).reshape(h, w)


def read_yaml(path: Path) -> dict[str, str]:
    out = {}
    for line in path.read_text().splitlines():
        key, value = line.split(":", 1)
        out[key.strip()] = value.strip()
    return out


@pytest.mark.parametrize("mode", ["trinary", "scale"])
def test_map_server_pair_follows_map_saver_conventions(
    mapped: sogm.SemanticGrid, tmp_path: Path, mode: str
) -> None:
    yaml_path = tmp_path / "map.yaml"
    mapped.save_map_server("obstacle", yaml_path, mode=mode)
    fields = read_yaml(yaml_path)
    assert fields["image"] == "map.pgm"
    assert fields["mode"] == mode
    assert float(fields["resolution"]) == 0.05
    assert [float(v) for v in fields["origin"].strip("[]").split(",")] == [-0.4, 1.25, 0.0]
    assert fields["negate"] == "0"
    assert float(fields["occupied_thresh"]) == 0.65
    assert float(fields["free_thresh"]) == 0.196
    img = read_pgm(tmp_path / "map.pgm")
    k = mapped.layer_index("obstacle")
    p = mapped.probabilities()[..., k]
    seen = mapped.counts[..., k] > 0
    occ = np.where(seen, np.round(100 * p), -1)
    if mode == "trinary":
        expected = np.full(occ.shape, 205)
        expected[(occ >= 0) & (occ <= 19.6)] = 254
        expected[occ >= 65] = 0
    else:
        expected = np.where(seen, np.round(255 * (1 - p)), 205)
    # The image's first row is the map's top row.
    np.testing.assert_array_equal(img, expected[::-1].astype(np.uint8))
    assert set(np.unique(img)) <= ({0, 205, 254} if mode == "trinary" else set(range(256)))


@pytest.mark.parametrize("mode", ["trinary", "scale"])
def test_map_server_import_reads_as_map_server_does(
    mapped: sogm.SemanticGrid, tmp_path: Path, mode: str
) -> None:
    yaml_path = tmp_path / "map.yaml"
    mapped.save_map_server("obstacle", yaml_path, mode=mode)
    img = read_pgm(tmp_path / "map.pgm")[::-1].astype(float)
    # map_server: p = (255 - value) / 255; > occupied -> 100, < free -> 0, else
    # unknown (trinary) or 1 + 98 * ratio (scale).
    p = (255 - img) / 255
    ratio = (p - 0.196) / (0.65 - 0.196)
    middle = -1 if mode == "trinary" else np.trunc(1 + 98 * ratio)
    occ = np.where(p > 0.65, 100, np.where(p < 0.196, 0, middle))
    back = sogm.SemanticGrid.from_map_server(yaml_path, layer="obstacle")
    assert back.shape == (23, 37, 3) and back.origin == (-0.4, 1.25)
    k = back.layer_index("obstacle")
    known = occ >= 0
    np.testing.assert_array_equal(back.counts[..., k] > 0, known)
    prior = np.clip(occ / 100, 1e-6, 1 - 1e-6)
    np.testing.assert_allclose(
        back.log_odds[..., k][known],
        np.clip(np.log(prior / (1 - prior)), -2, 3.5)[known],
        rtol=1e-5,
    )
    if mode == "scale":
        # Within quantisation: the pixel holds p to 1/510.
        seen = mapped.counts[..., mapped.layer_index("obstacle")] > 0
        np.testing.assert_allclose(
            p[seen], mapped.probabilities()[..., 1][seen], atol=1 / 510 + 1e-9
        )
    # Into an existing grid of the same geometry; other geometry is refused.
    g = sogm.SemanticGrid(37, 23, 0.05, origin=(-0.4, 1.25))
    g.set_prior_from_map_server("obstacle", yaml_path)
    np.testing.assert_array_equal(g.log_odds, back.log_odds)
    with pytest.raises(sogm.GeometryMismatchError):
        sogm.SemanticGrid(37, 23, 0.1, origin=(-0.4, 1.25)).set_prior_from_map_server(0, yaml_path)


def test_map_server_files_with_comments_p2_and_negate(tmp_path: Path) -> None:
    (tmp_path / "m.pgm").write_text("P2\n# hand made\n3 2\n255\n0 254 205\n100 128 255\n")
    (tmp_path / "m.yaml").write_text(
        "image: m.pgm  # relative to this file\nresolution: 0.5\norigin: [1.0, -2.0, 0.0]\n"
        "negate: 1\noccupied_thresh: 0.65\nfree_thresh: 0.196\nunknown_key: ignored\n"
    )
    g = sogm.SemanticGrid.from_map_server(tmp_path / "m.yaml", layer="corner")
    assert (g.width, g.height, g.resolution, g.origin) == (3, 2, 0.5, (1.0, -2.0))
    data, _ = g.to_occupancy_grid("corner")
    # negate: value c becomes 255 - c; p = c / 255. Bottom image row is map row 0.
    # Row 0 (image row 1): 100 -> p .39 unknown, 128 -> .50 unknown, 255 -> 1.0 occupied.
    # Row 1 (image row 0): 0 -> free, 254 -> occupied, 205 -> .80 occupied.
    assert list(data) == [-1, -1, 97, 12, 97, 97]


def test_bad_map_server_files_are_refused(tmp_path: Path) -> None:
    (tmp_path / "m.pgm").write_bytes(b"P5\n4 4\n255\n" + bytes(8))
    base = (
        "image: m.pgm\nresolution: 0.5\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    (tmp_path / "m.yaml").write_text(base)
    with pytest.raises(sogm.FileFormatError, match="truncated"):
        sogm.SemanticGrid.from_map_server(tmp_path / "m.yaml")
    (tmp_path / "r.yaml").write_text(base.replace("[0.0, 0.0, 0.0]", "[0.0, 0.0, 0.5]"))
    with pytest.raises(sogm.FileFormatError, match="yaw"):
        sogm.SemanticGrid.from_map_server(tmp_path / "r.yaml")
    (tmp_path / "n.yaml").write_text(base.replace("negate: 0\n", ""))
    with pytest.raises(sogm.FileFormatError, match="negate"):
        sogm.SemanticGrid.from_map_server(tmp_path / "n.yaml")
    (tmp_path / "huge.pgm").write_bytes(b"P5\n1000000 1000000\n255\n")
    (tmp_path / "h.yaml").write_text(base.replace("m.pgm", "huge.pgm"))
    with pytest.raises(sogm.SogmError, match="limit"):
        sogm.SemanticGrid.from_map_server(tmp_path / "h.yaml")
