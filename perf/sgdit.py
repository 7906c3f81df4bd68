"""SGDiT inference cost: ms per output frame and peak RAM for the paper-size and the demo model.

Usage: python perf/sgdit.py [--frames 300] [--steps 8] [--tokens 60] [--repeats 1] [--device cpu|cuda]
       [--presets paper demo]

Each preset runs in a fresh subprocess: random weights (initialisation excluded from the timing), conditioning
features of the paper's widths (1024-D acoustic, 2560-D text, or the demo encoders' 85-D / 384-D), batch size
one, one warm-up generation, then ``--repeats`` timed generations of one ``--frames``-frame clip with ``--steps``
Euler steps (CFG scale 1).  Reported: generation time / output frames (ms per frame), peak RSS of the process
(``resource.ru_maxrss``) and its increase over the RSS before the model was built.  The paper reports 5.96
ms/frame end to end on a Jetson AGX Orin (including feature encoding, which is not measured here).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

PAPER_MS_PER_FRAME = 5.96
ROOT = Path(__file__).resolve().parent.parent
DIMS = {"paper": (1024, 2560), "demo": (85, 384)}


def measure(preset: str, frames: int, steps: int, tokens: int, repeats: int, device: str) -> dict:
    """Time one preset in this process (call from a fresh process for a clean peak-RSS figure)."""
    import numpy as np
    import psutil
    import torch

    from benchmark.baselines.sgdit.config import model_preset
    from benchmark.baselines.sgdit.data import Example, collate
    from benchmark.baselines.sgdit.model import SGDiT, count_parameters
    from benchmark.baselines.sgdit.predict import sample_batch

    audio_dim, text_dim = DIMS[preset]
    before = psutil.Process().memory_info().rss
    torch.manual_seed(0)
    config = model_preset(preset, audio_dim=audio_dim, text_dim=text_dim)
    model = SGDiT(config)
    for p in model.parameters():  # random (non-zero) weights everywhere, so no branch is trivially zero
        torch.nn.init.normal_(p, std=0.02)
    model = model.to(device).eval()
    rng = np.random.default_rng(0)
    duration = frames / config.fps
    example = Example("perf", rng.normal(size=(frames, audio_dim)).astype(np.float32),
                      rng.normal(size=(tokens, text_dim)).astype(np.float32), np.linspace(0, duration, tokens))
    batch = collate([example], config.fps).to(device)

    def generate() -> None:
        noise = torch.randn(1, frames, config.motion_dim, device=device)
        sample_batch(model, batch, noise, steps)
        if device.startswith("cuda"):
            torch.cuda.synchronize()

    generate()  # warm-up
    started = time.perf_counter()
    for _ in range(repeats):
        generate()
    seconds = (time.perf_counter() - started) / repeats
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    result = {"preset": preset, "parameters": count_parameters(model), "frames": frames, "steps": steps,
              "tokens": tokens, "device": device, "threads": torch.get_num_threads(), "seconds": seconds,
              "ms_per_frame": 1000.0 * seconds / frames, "peak_rss_mib": peak / 2**20,
              "peak_increase_mib": (peak - before) / 2**20}
    if device.startswith("cuda"):
        result["cuda_peak_mib"] = torch.cuda.max_memory_allocated() / 2**20
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--steps", type=int, default=8)
    parser.add_argument("--tokens", type=int, default=60, help="transcript tokens (about 10 s of speech)")
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--presets", nargs="+", default=["paper", "demo"], choices=sorted(DIMS))
    parser.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(measure(args.child, args.frames, args.steps, args.tokens, args.repeats, args.device)))
        return
    print(f"SGDiT generation, batch 1, {args.frames} frames, {args.steps} Euler steps, {args.tokens} tokens, "
          f"device {args.device} ({os.cpu_count()} CPUs visible); paper: {PAPER_MS_PER_FRAME} ms/frame "
          "(Jetson AGX Orin, end to end)")
    for preset in args.presets:
        command = [sys.executable, __file__, "--child", preset, "--frames", str(args.frames), "--steps",
                   str(args.steps), "--tokens", str(args.tokens), "--repeats", str(args.repeats), "--device",
                   args.device]
        env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
        done = subprocess.run(command, capture_output=True, text=True, env=env, check=False)
        if done.returncode:
            print(f"{preset}: failed\n{done.stderr}")
            continue
        r = json.loads(done.stdout.strip().splitlines()[-1])
        print(f"{preset:>5}: {r['parameters'] / 1e6:7.2f} M params  {r['ms_per_frame']:8.2f} ms/frame "
              f"({r['ms_per_frame'] / PAPER_MS_PER_FRAME:5.2f} x paper's {PAPER_MS_PER_FRAME})  "
              f"{r['seconds']:6.2f} s/clip  peak RSS {r['peak_rss_mib']:7.1f} MiB "
              f"(+{r['peak_increase_mib']:.1f} MiB for model + generation), {r['threads']} threads"
              + (f", CUDA peak {r['cuda_peak_mib']:.1f} MiB" if "cuda_peak_mib" in r else ""))


if __name__ == "__main__":
    main()
