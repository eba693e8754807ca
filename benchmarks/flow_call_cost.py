"""What one call of the flow's inverse costs: zuko's (``BoxFlow.inverse``, as the sampler ran it
before) against the numpy one (``gandi.learn.generators.flow_inference.LeanInverse``, what ``FlowSampler``
runs on CPU), per batch size, for a flow of the default size (an NSF of 3 transforms of
(64, 64), 8 bins) with 3 action dims and a context of 20. One thread; the median of many calls
(calls alternate between the two, so a loaded machine slows both alike); the largest difference
between the two's outputs is printed beside, and the cost of a whole ``FlowSampler.sample_batch``
call on the numpy path (base noise, context scaling and the action box's units included).

Run: python benchmarks/flow_call_cost.py [--rows 3,64,256] [--calls 300] [--kind nsf] [--action-dim 3] [--context 20]
"""

from __future__ import annotations

import argparse
import time

# isort: off
import gandi  # noqa: F401  (before numpy: numpy's BLAS then runs one thread, as runs do; gandi/__init__.py)
import numpy as np
import torch

# isort: on
from gandi.learn.generators.flow import BoxFlow, FlowSampler, FlowSpec
from gandi.learn.generators.flow_inference import LeanInverse
from gandi.plan.data import ActionScaler, ContextScaler


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", default="3,64,256")
    parser.add_argument("--calls", type=int, default=300)
    parser.add_argument("--kind", default="nsf", choices=["nsf", "maf"])
    parser.add_argument("--action-dim", type=int, default=3)
    parser.add_argument("--context", type=int, default=20)
    args = parser.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    flow = BoxFlow(FlowSpec(args.action_dim, (args.context,), kind=args.kind)).eval()
    lean = LeanInverse.from_flow(flow)
    d = args.action_dim
    sampler = FlowSampler(
        flow, ActionScaler(np.zeros(d), np.ones(d)), ContextScaler(np.zeros(args.context), np.ones(args.context))
    )
    rng = np.random.default_rng(0)
    print(f"{args.kind}, 3 transforms of (64, 64), action dim {args.action_dim}, context {args.context}, one thread")
    print(f"{'rows':>6} {'zuko ms':>9} {'lean ms':>9} {'speed-up':>9} {'max |diff|':>11} {'sampler ms':>11}")
    for n in (int(r) for r in args.rows.split(",")):
        z = rng.standard_normal((n, args.action_dim), dtype=np.float32)
        c = rng.standard_normal((n, args.context), dtype=np.float32)
        zt, ct = torch.as_tensor(z), torch.as_tensor(c)
        times: dict[str, list[float]] = {"zuko": [], "lean": [], "sampler": []}
        with torch.no_grad():
            for _ in range(args.calls):
                t0 = time.perf_counter()
                ref = flow.inverse(zt, ct).numpy()
                t1 = time.perf_counter()
                out = lean(z, c)
                t2 = time.perf_counter()
                sampler.sample_batch(c, rng)
                t3 = time.perf_counter()
                times["zuko"].append(t1 - t0)
                times["lean"].append(t2 - t1)
                times["sampler"].append(t3 - t2)
        zuko_ms, lean_ms, sampler_ms = (1e3 * float(np.median(times[k])) for k in ("zuko", "lean", "sampler"))
        diff = float(np.abs(ref - out).max())
        print(f"{n:>6} {zuko_ms:>9.3f} {lean_ms:>9.3f} {zuko_ms / lean_ms:>8.1f}x {diff:>11.2e} {sampler_ms:>11.3f}")


if __name__ == "__main__":
    main()
