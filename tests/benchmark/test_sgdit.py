"""SGDiT reference baseline: attention eqs. (4)-(6), parameter bounds, loss masking, flow sampling, checkpoints,
training resume and prediction into a valid, reproducible submission."""

from __future__ import annotations

import dataclasses
import math
import zlib
from pathlib import Path

import numpy as np
import pytest
import torch

from benchmark.baselines.sgdit.attention import GlobalLocalCrossAttention
from benchmark.baselines.sgdit.checkpoint import (
    CheckpointError,
    CheckpointMeta,
    EncoderSpec,
    load_model,
    read_meta,
    read_weights,
    save_checkpoint,
)
from benchmark.baselines.sgdit.conditioning import AudioFeatures, TextTokens
from benchmark.baselines.sgdit.config import SGDiTConfig, TrainRecipe, model_preset, recipe_preset
from benchmark.baselines.sgdit.data import Example, collate
from benchmark.baselines.sgdit.flow import euler_sample, flow_loss, interpolate
from benchmark.baselines.sgdit.model import SGDiT, sinusoidal_table


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    """Tiny models: one intra-op thread is faster (and robust to a busy machine); restored afterwards."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


TINY = SGDiTConfig(num_blocks=1, dim=16, num_heads=2, ffn_dim=32, audio_dim=6, text_dim=8, time_embed_dim=16)


# ----------------------------------------------------------------------------------------------------------------
# fakes of the conditioning encoders (same interface as benchmark.baselines.sgdit.conditioning)

class FakeAudioEncoder:
    name = "fake-audio-v1"
    dim = 6

    def encode(self, samples: np.ndarray, sample_rate: int) -> AudioFeatures:
        hop = sample_rate // 50
        count = max(1, samples.size // hop)
        frames = np.resize(samples, count * hop).reshape(count, hop).astype(np.float64)
        values = np.stack([np.sqrt((frames ** 2).mean(1)), np.abs(frames).mean(1), frames.mean(1), frames.max(1),
                           frames.min(1), np.abs(np.diff(frames, axis=1)).mean(1)], axis=1)
        return AudioFeatures(values.astype(np.float32), (np.arange(count) + 0.5) * hop / sample_rate)


class FakeTextEncoder:
    name = "fake-text-v1"
    dim = 8
    max_tokens = 256

    def encode(self, transcript: str, words) -> TextTokens:
        words = tuple(words)[: self.max_tokens]
        rows = [np.random.default_rng(zlib.crc32(w.text.encode())).normal(size=self.dim) for w in words]
        embeddings = np.asarray(rows, np.float32).reshape(len(words), self.dim)
        intervals = np.asarray([(w.start, w.end) for w in words], np.float64).reshape(len(words), 2)
        return TextTokens(embeddings, intervals, tuple(w.text for w in words))


def fake_encoders():
    from benchmark.baselines.sgdit.train import custom_encoders

    return custom_encoders(FakeAudioEncoder(), FakeTextEncoder())


# ----------------------------------------------------------------------------------------------------------------
# attention

def literal_weights(q, k, frame_times, token_centres, token_mask, gamma, sigma, delta, alpha, kappa):
    """Eqs. (4)-(6) frame by frame and token by token in float64 Python arithmetic."""
    batch, heads, frames, _ = q.shape
    tokens = k.shape[2]
    out = np.zeros((batch, heads, frames, tokens))
    for b in range(batch):
        valid = [n for n in range(tokens) if bool(token_mask[b, n])]
        for h in range(heads):
            for tau in range(frames):
                if not valid:
                    continue
                qv = q[b, h, tau].double().numpy()
                q_hat = qv / math.sqrt(float(qv @ qv) + 1e-6)
                s, prior = {}, {}
                for n in valid:
                    kv = k[b, h, n].double().numpy()
                    s[n] = float(gamma[h]) * float(q_hat @ (kv / math.sqrt(float(kv @ kv) + 1e-6)))
                    u, m = float(frame_times[b, tau]), float(token_centres[b, n])
                    prior[n] = -((u - m - float(delta[h])) ** 2) / (2.0 * float(sigma[h]) ** 2)
                z_global = sum(math.exp(s[n]) for n in valid)
                z_local = sum(math.exp(s[n] + max(prior[n], -kappa)) for n in valid)
                support = float(alpha[h]) * max(math.exp(prior[n]) for n in valid)
                for n in valid:
                    global_w = math.exp(s[n]) / z_global
                    local_w = math.exp(s[n] + max(prior[n], -kappa)) / z_local
                    out[b, h, tau, n] = (1.0 - support) * global_w + support * local_w
    return out


def test_attention_matches_literal_equations():
    torch.manual_seed(0)
    attention = GlobalLocalCrossAttention(TINY).double()
    with torch.no_grad():
        for raw in (attention.raw_gamma, attention.raw_sigma, attention.raw_delta, attention.raw_alpha):
            raw.copy_(torch.randn(2, dtype=torch.float64) * 2)
    batch, frames, tokens = 3, 9, 5
    q = torch.randn(batch, 2, frames, 8, dtype=torch.float64)
    k = torch.randn(batch, 2, tokens, 8, dtype=torch.float64)
    frame_times = torch.arange(frames, dtype=torch.float64).repeat(batch, 1) / 30.0 * 20
    frame_times[0, -1] = 1000.0                                  # far from every token: no local share
    centres = torch.rand(batch, tokens, dtype=torch.float64) * 5
    mask = torch.ones(batch, tokens, dtype=torch.bool)
    mask[1, 3:] = False                                           # padding
    mask[2, :] = False                                            # no transcript at all
    weights = attention.weights(q, k, frame_times, centres, mask)
    p = attention.parameters_bounded()
    expected = literal_weights(q, k, frame_times, centres, mask, *(p[n].detach() for n in ("gamma", "sigma",
                               "delta", "alpha")), TINY.kappa)
    np.testing.assert_allclose(weights.detach().numpy(), expected, atol=1e-12)
    assert torch.all(weights[1, :, :, 3:] == 0) and torch.all(weights[2] == 0)
    np.testing.assert_allclose(weights[:2].sum(-1).detach().numpy(), 1.0, atol=1e-12)
    # the far frame is exactly the global (content-only) softmax
    gamma = p["gamma"].detach().view(-1, 1)
    q_hat = q[0, :, -1] / q[0, :, -1].norm(dim=-1, keepdim=True)
    k_hat = k[0] / k[0].norm(dim=-1, keepdim=True)
    global_w = torch.softmax(gamma * torch.einsum("hc,hnc->hn", q_hat, k_hat), dim=-1)
    np.testing.assert_allclose(weights[0, :, -1].detach().numpy(), global_w.numpy(), atol=1e-6)


@pytest.mark.parametrize("value", [1e6, -1e6, float("inf"), -float("inf"), None])
def test_attention_parameter_bounds_hold_for_any_raw_value(value):
    attention = GlobalLocalCrossAttention(model_preset("paper"))
    with torch.no_grad():
        for raw in (attention.raw_gamma, attention.raw_sigma, attention.raw_delta, attention.raw_alpha):
            raw.copy_(torch.randn(8) * 1e3 if value is None else torch.full((8,), value))
    p = {k: v.detach() for k, v in attention.parameters_bounded().items()}
    assert all(torch.isfinite(v).all() for v in p.values())
    assert torch.all((p["gamma"] >= 1) & (p["gamma"] <= 16))
    assert torch.all((p["sigma"] >= 0.25) & (p["sigma"] <= 2))
    assert torch.all((p["delta"] >= -0.5) & (p["delta"] <= 0.5))
    assert torch.all((p["alpha"] >= 0) & (p["alpha"] <= 0.5))


# ----------------------------------------------------------------------------------------------------------------
# model and loss

def random_batch(rng, lengths=(20, 13), tokens=(4, 2), config=TINY):
    examples = [Example(f"c{i}", rng.normal(size=(t, config.audio_dim)).astype(np.float32),
                        rng.normal(size=(n, config.text_dim)).astype(np.float32), np.sort(rng.uniform(0, t / 30, n)),
                        rng.normal(size=(t, config.motion_dim)).astype(np.float32), offset=i * 7)
                for i, (t, n) in enumerate(zip(lengths, tokens, strict=True))]
    return collate(examples, config.fps)


def velocity(model, batch, x_t, t, keep=None):
    return model(x_t, t, batch.audio, batch.text, batch.frame_times, batch.token_centres, batch.frame_mask,
                 batch.token_mask, keep)


def test_padded_frames_do_not_change_the_loss_or_valid_outputs():
    torch.manual_seed(1)
    model = SGDiT(TINY)
    for p in model.parameters():  # leave the zero initialisation so padding could matter everywhere
        torch.nn.init.normal_(p, std=0.3)
    batch = random_batch(np.random.default_rng(0))
    noise = torch.randn(batch.motion.shape)
    t = torch.tensor([0.3, 0.8])
    x_t, target = interpolate(batch.motion, noise, t)
    v = velocity(model, batch, x_t, t)
    loss = flow_loss(v, target, batch.frame_mask)
    pad = ~batch.frame_mask
    garbage = dataclasses.replace(batch, audio=torch.where(pad[..., None], 1e3, batch.audio),
                                  frame_times=torch.where(pad, -50.0, batch.frame_times))
    x_bad = torch.where(pad[..., None], 1e3, x_t)
    target_bad = torch.where(pad[..., None], -1e3, target)
    v_bad = velocity(model, garbage, x_bad, t)
    loss_bad = flow_loss(v_bad, target_bad, batch.frame_mask)
    assert torch.allclose(v[batch.frame_mask], v_bad[batch.frame_mask], atol=1e-5)
    for a, b in ((loss.total, loss_bad.total), (loss.flow, loss_bad.flow), (loss.temp, loss_bad.temp)):
        assert torch.allclose(a, b, atol=1e-6)


def test_positions_start_as_sinusoids():
    table = sinusoidal_table(5, 6)
    tau, i = 3, 1                                   # column 2i = sin(tau w_i), 2i + 1 = cos(tau w_i)
    w = 10_000.0 ** (-2 * i / 6)
    assert table[tau, 2 * i].item() == pytest.approx(math.sin(tau * w), abs=1e-6)
    assert table[tau, 2 * i + 1].item() == pytest.approx(math.cos(tau * w), abs=1e-6)
    assert sinusoidal_table(4, 7).shape == (4, 7)
    model = SGDiT(dataclasses.replace(TINY, max_frames=40))
    torch.testing.assert_close(model.position.detach(), sinusoidal_table(40, TINY.dim))


def test_flow_loss_terms_match_the_definition():
    predicted, target = torch.zeros(1, 4, 2), torch.zeros(1, 4, 2)
    predicted[0, 1, 0] = 2.0                       # frame 1 wrong by 2 in one feature
    mask = torch.tensor([[True, True, True, False]])
    loss = flow_loss(predicted, target, mask, lambda_temp=0.5)
    assert float(loss.flow) == pytest.approx(4.0 / (3 * 2))
    assert float(loss.temp) == pytest.approx((4.0 + 4.0) / (2 * 2))  # pairs (0,1), (1,2)
    assert float(loss.total) == pytest.approx(float(loss.flow) + 0.5 * float(loss.temp))


def test_audio_only_and_dropped_conditions_are_finite():
    torch.manual_seed(2)
    config = dataclasses.replace(TINY, modality="audio")
    model = SGDiT(config)
    for p in model.parameters():
        torch.nn.init.normal_(p, std=0.3)
    batch = random_batch(np.random.default_rng(1), config=config)
    x = torch.randn(batch.motion.shape, requires_grad=True)
    out = velocity(model, batch, x, torch.tensor([0.5, 0.1]), torch.tensor([True, False]))
    out.square().sum().backward()
    assert torch.isfinite(out).all() and torch.isfinite(x.grad).all()
    assert all(torch.isfinite(p.grad).all() for p in model.parameters() if p.grad is not None)


def test_tiny_model_overfits_one_batch():
    torch.manual_seed(3)
    config = dataclasses.replace(TINY, num_blocks=1, dim=32, num_heads=2, ffn_dim=64)
    model = SGDiT(config)
    batch = random_batch(np.random.default_rng(2), lengths=(16, 12), config=config)
    noise = torch.randn(batch.motion.shape)
    t = torch.tensor([0.25, 0.7])
    x_t, target = interpolate(batch.motion, noise, t)
    optimizer = torch.optim.AdamW(model.parameters(), lr=3e-3, weight_decay=1e-4)
    losses = []
    for _ in range(150):
        loss = flow_loss(velocity(model, batch, x_t, t), target, batch.frame_mask).total
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    assert losses[-1] < losses[0] / 10, (losses[0], losses[-1])


def test_euler_with_the_exact_velocity_reaches_the_data_point():
    x1 = torch.randn(3, 11, 39, dtype=torch.float64)
    noise = torch.randn_like(x1)
    # paper convention: X_t = t X + (1 - t) eps, so for one data point the exact field is (x1 - x) / (1 - t)
    t = torch.tensor([0.0, 0.4, 0.9], dtype=torch.float64)
    x_t, target = interpolate(x1, noise, t)
    exact = (x1 - x_t) / (1 - t).view(-1, 1, 1)
    torch.testing.assert_close(exact, target)
    for steps in (1, 8, 25):
        out = euler_sample(lambda x, tt: (x1 - x) / (1 - tt).view(-1, 1, 1), noise, steps)
        torch.testing.assert_close(out, x1)
    with pytest.raises(ValueError, match="at least one step"):
        euler_sample(lambda x, tt: x, noise, 0)


def test_checkpoint_round_trip(tmp_path):
    from beat2g1.motion import NormStats

    torch.manual_seed(4)
    model = SGDiT(TINY)
    for p in model.parameters():
        torch.nn.init.normal_(p, std=0.1)
    stats = NormStats(mean=np.arange(39.0), std=np.ones(39), num_frames=10)
    meta = CheckpointMeta(TINY, recipe_preset("demo"), EncoderSpec("offline", "a", 6), EncoderSpec("minilm", "t", 8,
                          None, 256), "ab" * 32, stats, 7, {"val_loss": 0.5}, 0.5, ("x",))
    path = save_checkpoint(tmp_path / "c.safetensors", meta, model.state_dict(), model.state_dict())
    loaded, meta2 = load_model(path)
    assert meta2.to_json() == meta.to_json() and read_meta(path).config == TINY
    for name, value in model.state_dict().items():
        assert torch.equal(loaded.state_dict()[name], value)
        assert torch.equal(read_weights(path, "model")[name], value)
    with pytest.raises(ValueError, match="not a safetensors|SGDiT"):
        (tmp_path / "bad.safetensors").write_bytes(b"nonsense")
        read_meta(tmp_path / "bad.safetensors")
    with pytest.raises(CheckpointError, match="no such SGDiT checkpoint"):
        read_meta(tmp_path / "missing.safetensors")


def test_presets_and_recipes():
    paper = model_preset("paper")
    assert (paper.num_blocks, paper.dim, paper.num_heads, paper.ffn_dim) == (12, 768, 8, 2048)
    recipe = recipe_preset("paper")
    assert (recipe.lr, recipe.weight_decay, recipe.grad_clip, recipe.lambda_temp, recipe.cond_dropout,
            recipe.ema_decay) == (3e-4, 1e-4, 1.0, 0.5, 0.1, 0.999)
    demo = recipe_preset("demo")  # a named recipe: only the documented fields differ from the paper's
    assert (demo.weight_decay, demo.grad_clip, demo.lambda_temp, demo.cond_dropout) == (1e-4, 1.0, 0.5, 0.1)
    with pytest.raises(ValueError, match="unknown SGDiT preset"):
        model_preset("huge")
    with pytest.raises(ValueError, match="divisible"):
        SGDiTConfig(dim=10, num_heads=3)


# ----------------------------------------------------------------------------------------------------------------
# training, resume and prediction on the demo dataset

TEST_RECIPE = TrainRecipe(name="test", steps=4, batch_size=2, max_frames=48, val_every=2, holdout_every=10,
                          val_repeats=1)


@pytest.fixture(scope="module")
def trained(demo_run, tmp_path_factory):
    from benchmark.baselines.sgdit.train import train

    out, _ = demo_run
    dataset = out / "dataset"
    folder = tmp_path_factory.mktemp("sgdit")
    result = train(dataset, folder / "run", TINY, TEST_RECIPE, encoders=fake_encoders(), progress=False)
    return dataset, folder, result


def test_training_writes_checkpoints_and_resumes_exactly(trained):
    from benchmark.baselines.sgdit.train import train

    dataset, folder, result = trained
    assert result.step == 4 and result.best is not None and len(result.history) == 2
    meta = read_meta(result.last)
    assert meta.step == 4 and meta.holdout_clip_ids and meta.best_val_loss == min(r["val_loss"] for r in
                                                                                 result.history)
    assert len(meta.dataset_manifest_sha256) == 64
    half = train(dataset, folder / "resumed", TINY, TEST_RECIPE, encoders=fake_encoders(), progress=False,
                 stop_at_step=2)
    assert half.step == 2
    resumed = train(dataset, folder / "resumed", TINY, TEST_RECIPE, encoders=fake_encoders(), resume=True,
                    progress=False)
    assert resumed.step == 4
    for which in ("model", "ema"):
        a, b = read_weights(result.last, which), read_weights(resumed.last, which)
        assert all(torch.equal(a[n], b[n]) for n in a)
    with pytest.raises(ValueError, match="cannot resume"):
        train(dataset, folder / "resumed", dataclasses.replace(TINY, dim=32), TEST_RECIPE, encoders=fake_encoders(),
              resume=True, progress=False)


def test_a_time_box_fits_the_step_count_and_is_recorded(trained, tmp_path):
    from benchmark.baselines.sgdit.config import size_name
    from benchmark.baselines.sgdit.predict import training_budget
    from benchmark.baselines.sgdit.train import train

    dataset, _, fixed = trained
    boxed = train(dataset, tmp_path / "boxed", TINY, TEST_RECIPE, encoders=fake_encoders(), progress=False,
                  time_box_s=1.5)
    meta = read_meta(boxed.last)
    assert meta.budget.time_box_s == 1.5 and meta.budget.device == "cpu" and meta.recipe.steps > TEST_RECIPE.steps
    assert boxed.step == meta.step <= meta.recipe.steps and 0.0 < meta.budget.seconds < 1.5 + 0.5
    assert dataclasses.replace(meta.recipe, steps=TEST_RECIPE.steps) == TEST_RECIPE  # only the step count fitted
    assert training_budget(meta) == (f"{size_name(TINY)}-size: {meta.step} steps, {meta.budget.seconds / 60:.1f} "
                                     f"min CPU (time box 0.025 min), recipe test")
    assert read_meta(fixed.last).budget.time_box_s is None
    assert size_name(model_preset("demo", audio_dim=7)) == "demo" and size_name(TINY) == f"{TINY.num_blocks}x{TINY.dim}"
    with pytest.raises(ValueError, match="time box"):
        train(dataset, tmp_path / "boxed", TINY, TEST_RECIPE, encoders=fake_encoders(), progress=False,
              time_box_s=1.0, resume=True)


def test_predict_writes_a_valid_reproducible_submission(trained, tmp_path):
    from benchmark.baselines.sgdit.predict import predict
    from benchmark.submission import open_submission, validate

    dataset, folder, result = trained
    first = predict(result.best, dataset, samples=2, out=tmp_path / "a", seed=3, encoders=fake_encoders(),
                    progress=False)
    report = validate(first, dataset, "val")
    assert report.ok, [str(e) for e in report.errors]
    again = predict(result.best, dataset, samples=2, out=tmp_path / "b", seed=3, encoders=fake_encoders(),
                    progress=False)
    other = predict(result.best, dataset, samples=1, out=tmp_path / "c", seed=4, encoders=fake_encoders(),
                    progress=False)
    sub_a, sub_b, sub_c = (open_submission(p) for p in (first, again, other))
    assert sub_a.info.seeds == (3, 4) and sub_a.clip_ids == sub_b.clip_ids
    assert sub_a.info.method.endswith(f"-size: {result.step} steps, {read_meta(result.best).budget.seconds / 60:.1f} "
                                      "min CPU, recipe test")  # its training budget, in every table
    for clip_id in sub_a.clip_ids:
        for k in (0, 1):
            assert Path(sub_a.sample_path(clip_id, k)).read_bytes() == Path(sub_b.sample_path(clip_id, k)).read_bytes()
        # seed 4 sample 0 is seed 3 sample 1
        np.testing.assert_allclose(sub_c.load_array(clip_id, 0), sub_a.load_array(clip_id, 1), atol=1e-5)
        assert not np.array_equal(sub_a.load_array(clip_id, 0), sub_a.load_array(clip_id, 1))
    with pytest.raises(ValueError, match="custom encoder"):
        predict(result.best, dataset, samples=1, out=tmp_path / "d", progress=False)
    smoothed = open_submission(predict(result.best, dataset, samples=1, out=tmp_path / "e", seed=3, smooth_sigma=1.5,
                                       encoders=fake_encoders(), progress=False))
    assert "smoothed (sigma 1.5 frames)" in smoothed.info.method
    assert "Gaussian smoothing of the output, sigma 1.5 frames" in smoothed.info.runtime.notes
    assert "smooth" not in sub_a.info.method + sub_a.info.runtime.notes
    for clip_id in sub_a.clip_ids:
        rough, smooth = sub_a.load_array(clip_id, 0), smoothed.load_array(clip_id, 0)
        assert np.abs(np.diff(smooth, 2, axis=0)).mean() < np.abs(np.diff(rough, 2, axis=0)).mean()


def test_predict_on_worker_processes_writes_the_same_clips_streamed(trained, tmp_path):
    from benchmark.baselines.sgdit.predict import predict
    from benchmark.submission import open_submission, validate

    dataset, _, result = trained
    one = open_submission(predict(result.best, dataset, samples=2, out=tmp_path / "one", seed=3,
                                  encoders=fake_encoders(), progress=False))
    runs = [open_submission(predict(result.best, dataset, samples=2, out=tmp_path / name, seed=3, workers=2,
                                    encoders=fake_encoders(), progress=False)) for name in ("two", "again")]
    assert validate(runs[0].folder, dataset, "val").ok
    assert runs[0].clip_ids == one.clip_ids and runs[0].info.seeds == one.info.seeds
    for clip_id in one.clip_ids:
        for k in (0, 1):   # one torch thread per worker: the same bytes every time, and the one-process values
            assert Path(runs[0].sample_path(clip_id, k)).read_bytes() == Path(runs[1].sample_path(clip_id, k)
                                                                              ).read_bytes()
            np.testing.assert_allclose(runs[0].load_array(clip_id, k), one.load_array(clip_id, k), atol=1e-4)


def test_smooth_frames_is_a_unit_gaussian_along_time():
    from benchmark.baselines.sgdit.predict import smooth_frames

    impulse = np.zeros((2, 41, 3))
    impulse[:, 20, 1] = 1.0
    out = smooth_frames(impulse, 2.0)
    offsets = np.arange(-8, 9)                          # truncated at 4 sigma
    kernel = np.exp(-offsets**2 / (2 * 2.0**2))
    np.testing.assert_allclose(out[:, 12:29, 1], np.broadcast_to(kernel / kernel.sum(), (2, 17)), atol=1e-12)
    assert np.all(out[..., [0, 2]] == 0) and out[:, :12].sum() == 0
    constant = np.full((30, 4), 0.7)
    np.testing.assert_allclose(smooth_frames(constant, 3.0), constant)
    assert smooth_frames(impulse, 0.0) is impulse
    with pytest.raises(ValueError, match="sigma"):
        smooth_frames(impulse, -1.0)
