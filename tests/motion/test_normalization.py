import json

import numpy as np
import pytest

from beat2g1.motion import FEATURE_NAMES, NormStats


@pytest.fixture
def clips():
    rng = np.random.default_rng(5)
    clips = [rng.normal(loc=rng.normal(size=39) * 3, scale=rng.uniform(0.1, 2, 39), size=(n, 39))
             for n in (1, 17, 600, 250)]
    clips[2][:, 20] = 0.25  # a joint that never moves
    clips[0][:, 20] = clips[1][:, 20] = clips[3][:, 20] = 0.25
    return clips


def test_equals_statistics_of_concatenation(clips):
    stats = NormStats.from_clips(clips)
    everything = np.concatenate(clips)
    np.testing.assert_allclose(stats.mean, everything.mean(axis=0), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(stats.std, everything.std(axis=0), rtol=1e-12, atol=1e-13)
    assert stats.num_frames == everything.shape[0] and stats.feature_names == FEATURE_NAMES


def test_normalize_is_eq3_and_inverts(clips):
    stats = NormStats.from_clips(clips)
    x = stats.normalize(clips[2])
    column = 3
    np.testing.assert_allclose(x[:, column], (clips[2][:, column] - stats.mean[column]) / stats.std[column])
    np.testing.assert_allclose(stats.denormalize(x), clips[2], atol=1e-12)
    assert stats.std[20] == 0.0 and np.all(x[:, 20] == 0.0)  # constant feature -> 0, not inf
    normalized_all = stats.normalize(np.concatenate(clips))
    np.testing.assert_allclose(normalized_all[:, :20].mean(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose(normalized_all[:, :20].std(axis=0), 1.0, atol=1e-12)


def test_json_round_trip_is_exact(tmp_path, clips):
    stats = NormStats.from_clips(clips)
    path = tmp_path / "norm_stats.json"
    stats.save(path)
    data = json.loads(path.read_text())
    assert [f["name"] for f in data["features"]] == list(FEATURE_NAMES)
    loaded = NormStats.load(path)
    np.testing.assert_array_equal(loaded.mean, stats.mean)
    np.testing.assert_array_equal(loaded.std, stats.std)
    assert (loaded.num_frames, loaded.std_floor, loaded.feature_names) == \
        (stats.num_frames, stats.std_floor, stats.feature_names)


def test_bad_files_and_inputs(tmp_path, clips):
    stats = NormStats.from_clips(clips)
    path = tmp_path / "s.json"
    data = stats.to_dict()
    data["features"][0]["name"] = "something_else"
    path.write_text(json.dumps(data))
    with pytest.raises(ValueError, match="do not match"):
        NormStats.load(path)
    path.write_text(json.dumps({**stats.to_dict(), "version": 99}))
    with pytest.raises(ValueError, match="field 'version'"):
        NormStats.load(path)
    path.write_text("{not json")
    with pytest.raises(ValueError, match="cannot read"):
        NormStats.load(path)
    with pytest.raises(ValueError, match=r"clips\[1\]: expected shape \(T, 39\)"):
        NormStats.from_clips([clips[0], np.zeros((4, 38))])
    with pytest.raises(ValueError, match="at least one clip"):
        NormStats.from_clips([])
    with pytest.raises(ValueError, match="mean: expected 39 finite"):
        NormStats(mean=np.zeros(38), std=np.ones(39))
