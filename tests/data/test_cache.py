import logging

import numpy as np
import pytest

from navfail.data import cache
from navfail.data.simulated import cache_path, load_episodes
from navfail.sim import SimConfig


def _arrays():
    return {"a": np.arange(1000, dtype=np.float32), "b": np.ones((3, 4), dtype=np.int8)}


def test_roundtrip_and_no_temp_files(tmp_path):
    p = cache.save(tmp_path / "x.npz", _arrays(), {"k": 1})
    arrays, meta = cache.load(p)
    assert meta == {"k": 1}
    assert np.array_equal(arrays["a"], _arrays()["a"])
    assert [f.name for f in tmp_path.iterdir()] == ["x.npz"]


@pytest.mark.parametrize("damage", ["truncate", "flip", "garbage", "empty"])
def test_corrupt_file_is_detected(tmp_path, damage):
    p = cache.save(tmp_path / "x.npz", _arrays(), {"k": 1})
    raw = bytearray(p.read_bytes())
    if damage == "truncate":
        p.write_bytes(raw[: len(raw) // 2])
    elif damage == "flip":
        # flip a byte inside array "a"'s data (uncompressed npz: payload is in the clear)
        i = raw.find(np.arange(1000, dtype=np.float32)[500:502].tobytes())
        assert i > 0
        raw[i] ^= 0xFF
        p.write_bytes(raw)
    elif damage == "garbage":
        p.write_bytes(b"not a zip file at all")
    else:
        p.write_bytes(b"")
    with pytest.raises(cache.CacheError, match=str(p.name)):
        cache.load(p)


def test_meta_mismatch_is_detected(tmp_path):
    p = cache.save(tmp_path / "x.npz", _arrays(), {"fingerprint": "abc"})
    with pytest.raises(cache.CacheError, match="fingerprint"):
        cache.load(p, {"fingerprint": "def"})


def test_load_or_build_rebuilds_corrupt_cache(tmp_path, caplog):
    calls = []

    def build():
        calls.append(1)
        return _arrays(), {"k": 1}

    p = tmp_path / "x.npz"
    _, _, hit = cache.load_or_build(p, build)
    assert (hit, len(calls)) == (False, 1)
    _, _, hit = cache.load_or_build(p, build)
    assert (hit, len(calls)) == (True, 1)
    p.write_bytes(p.read_bytes()[:100])
    with caplog.at_level(logging.WARNING):
        arrays, _, hit = cache.load_or_build(p, build)
    assert (hit, len(calls)) == (False, 2)
    assert "corrupt cache" in caplog.text
    assert np.array_equal(arrays["a"], _arrays()["a"])
    cache.load(p)  # the rebuilt file is valid


def test_failed_write_keeps_the_old_file(tmp_path, monkeypatch):
    p = cache.save(tmp_path / "x.npz", _arrays(), {"k": 1})
    before = p.read_bytes()

    def crash(f, **arrays):
        f.write(b"partial")
        raise KeyboardInterrupt

    monkeypatch.setattr(cache.np, "savez", crash)
    with pytest.raises(KeyboardInterrupt):
        cache.save(p, {"a": np.zeros(3)}, {})
    assert p.read_bytes() == before
    assert [f.name for f in tmp_path.iterdir()] == ["x.npz"]


def test_simulated_dataset_cache_hit_and_key(tmp_path):
    cfg = SimConfig.from_dict({"n_episodes": 5})
    ep1, hit1 = load_episodes(cfg, 0, tmp_path)
    ep2, hit2 = load_episodes(cfg, 0, tmp_path)
    assert (hit1, hit2) == (False, True)
    assert all(np.array_equal(a, ep2.arrays()[k]) for k, a in ep1.arrays().items())
    assert ep2.configuration_names == ep1.configuration_names
    other = SimConfig.from_dict({"n_episodes": 5, "world": {"n_obstacles": 9}})
    assert cache_path(other, 0, tmp_path) != cache_path(cfg, 0, tmp_path)
    assert cache_path(cfg, 1, tmp_path) != cache_path(cfg, 0, tmp_path)


@pytest.mark.parametrize("manifest", [b'{"sha256": {}}', b'[1, 2]', b'{"sha256": {}, "meta": 3}'])
def test_malformed_manifest_is_rebuilt(tmp_path, manifest):
    path = tmp_path / "c.npz"
    np.savez(path, __manifest__=np.frombuffer(manifest, dtype=np.uint8))
    with pytest.raises(cache.CacheError):
        cache.load(path)
    _, meta, hit = cache.load_or_build(
        path, lambda: ({"a": np.arange(3)}, {"k": 1}), expect_meta={"k": 1})
    assert not hit and meta == {"k": 1} and cache.load(path)[1] == {"k": 1}
