"""baseline: one generation of a (mu + lambda) evolution strategy in batched pytorch.

times parent selection, one-point crossover, mutation, replacement and the per-generation
statistics copy to the host (fitness evaluation is not timed) for eager, torch.compile and
cuda-graph variants at several (mu, L) sizes; prints a table and optionally writes json.

    python3 tests/bench/torch_generation.py --json torch_generation.json
    python3 tests/bench/torch_generation.py --device cpu --sizes 16x64 --reps 3
"""
import argparse
import gc
import json
import math
import statistics
import time

import torch

LOWER, UPPER = -5.12, 5.12
P_CROSS, P_MUT, SIGMA, ELITE = 0.7, 0.01, 0.1, 0.2
SIZES = [(mu, L) for mu in (100, 1000, 10000) for L in (512, 1024, 65536, 1048576)]


def shaped(f):
    # min-max standardised roulette weights: nan -> 0, all equal -> 1
    ok = ~torch.isnan(f)
    lo = torch.where(ok, f, math.inf).amin()
    hi = torch.where(ok, f, -math.inf).amax()
    span = hi - lo
    w = torch.where(span > 0, (f - lo) / span, torch.ones_like(f))
    return torch.where(ok, w, torch.zeros_like(f))


# default wheel: cumsum + searchsorted on uniform draws. preferred over torch.multinomial
# because it never syncs with the host, captures in cuda graphs and skips multinomial's
# normalisation and validation passes; --roulette multinomial times the alternative.
def roulette_cumsum(w, n):
    c = torch.cumsum(w, 0)
    u = torch.rand(n, device=w.device) * c[-1]
    return torch.searchsorted(c, u, right=True).clamp_(max=w.numel() - 1)


def roulette_multinomial(w, n):
    return torch.multinomial(w, n, replacement=True)


ROULETTES = {"cumsum": roulette_cumsum, "multinomial": roulette_multinomial}


def make_step(mu, L, device, roulette):
    lam = mu
    half = (lam + 1) // 2  # crossover pairs; an odd lambda drops the last child b
    n_elite = int(ELITE * mu)
    genes = torch.arange(L, device=device)

    def step(x, f, nx, nf, best):
        # x, f: pool of mu + lambda rows, parents in [:mu]; offspring are written to [mu:]
        # nx, nf: the other pool, receives the new parents in [:mu]; best: running max
        # 1. parent selection: 2 * half roulette draws over the parents
        mates = x[:mu].index_select(0, roulette(shaped(f[:mu]), 2 * half))
        p1, p2 = mates[:half], mates[half:]
        # 2. one-point crossover with cut in [1, L-1]; cut = L (no crossover) copies
        cut = torch.randint(1, L, (half, 1), device=device)
        cut = torch.where(torch.rand(half, 1, device=device) < P_CROSS, cut, L)
        head = genes < cut
        kids = x[mu:]
        nb = lam - half
        torch.where(head, p1, p2, out=kids[:half])
        torch.where(head[:nb], p2[:nb], p1[:nb], out=kids[half:])
        # 3. mutation: each gene with probability P_MUT gets + SIGMA * N(0, 1), then clamp
        miss = torch.rand_like(kids) >= P_MUT
        kids.add_(torch.empty_like(kids).normal_(0.0, SIGMA).masked_fill_(miss, 0.0))
        kids.clamp_(LOWER, UPPER)
        # 4. evaluation not timed: offspring fitness f[mu:] is a fixed vector
        # 5. replacement: best ELITE * mu survive, the rest by roulette over the whole pool
        order = torch.sort(torch.where(torch.isnan(f), -math.inf, f), descending=True).indices
        sel = torch.cat([order[:n_elite], roulette(shaped(f), mu - n_elite)])
        torch.index_select(x, 0, sel, out=nx[:mu])
        torch.index_select(f, 0, sel, out=nf[:mu])
        # 6. statistics of the new parents
        g = nf[:mu]
        fmax, arg = g.max(0)
        best.copy_(torch.fmax(best, fmax))
        return torch.stack([g.min(), fmax, g.mean(), g.std(0, correction=0), arg.to(g.dtype), best])

    return step


def measure(gen, warmup, reps, sync):
    # per-generation wall time in ms, including the host copy of the statistics
    count = 0

    def timed():
        nonlocal count
        t0 = time.perf_counter()
        gen(count)
        count += 1
        return (time.perf_counter() - t0) * 1e3

    warm = [timed() for _ in range(max(warmup, 1))]
    reps = reps or min(200, max(3, math.ceil(500.0 / max(min(warm), 1e-3))))
    sync()
    return [timed() for _ in range(reps)]


def run_variant(step, graphed, mu, L, args):
    dev = torch.device(args.device)
    torch.manual_seed(args.seed)
    # fresh parents and an initial offspring batch, uniform in bounds
    xa = torch.empty(2 * mu, L, device=dev).uniform_(LOWER, UPPER)
    fa = -torch.linalg.vector_norm(xa, dim=1).square()  # negated sphere, computed once
    # ping-pong pools: generation i reads pools[i % 2] and writes new parents to the other
    pools = [(xa, fa), (torch.empty_like(xa), fa.clone())]
    best = torch.full((), -math.inf, device=dev)

    def operands(i):
        return (*pools[i % 2], *pools[1 - i % 2], best)

    if graphed:
        side = torch.cuda.Stream()
        side.wait_stream(torch.cuda.current_stream())
        with torch.cuda.stream(side):
            for i in range(2):  # warm up (and compile) outside capture; even count keeps parity
                step(*operands(i))
        torch.cuda.current_stream().wait_stream(side)
        graphs, outs = [], []
        for i in range(2):  # one graph per pool direction, sharing one memory pool
            g = torch.cuda.CUDAGraph()
            with torch.cuda.graph(g, pool=graphs[0].pool() if graphs else None):
                outs.append(step(*operands(i)))
            graphs.append(g)

        def gen(i):
            graphs[i % 2].replay()
            return outs[i % 2].tolist()
    else:
        def gen(i):
            return step(*operands(i)).tolist()

    sync = torch.cuda.synchronize if dev.type == "cuda" else (lambda: None)
    return measure(gen, args.warmup, args.reps, sync)


def parse_sizes(text):
    return [tuple(int(v) for v in item.lower().split("x")) for item in text.split(",") if item]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", help='comma-separated MUxL list, e.g. "100x512,1000x65536"')
    ap.add_argument("--device", default="cuda")
    ap.add_argument("--warmup", type=int, default=5, help="untimed generations per variant")
    ap.add_argument("--reps", type=int, help="timed generations (default: about 0.5 s, 3..200)")
    ap.add_argument("--roulette", choices=sorted(ROULETTES), default="cumsum")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", metavar="PATH", help="write results as a json list (rewritten after each size)")
    ap.add_argument("--variants", help="comma-separated subset of eager,compile,cuda-graph,compile+cuda-graph")
    args = ap.parse_args()
    sizes = parse_sizes(args.sizes) if args.sizes else SIZES
    dev = torch.device(args.device)
    cuda = dev.type == "cuda"
    names = ["eager", "compile"] + (["cuda-graph", "compile+cuda-graph"] if cuda else [])
    if args.variants:
        names = [n for n in names if n in args.variants.split(",")]
    where = torch.cuda.get_device_name(dev) if cuda else args.device
    print(f"torch {torch.__version__} on {where}, roulette={args.roulette}", flush=True)

    rows = []
    with torch.no_grad():
        for mu, L in sizes:
            if L < 2 or mu < 1:
                print(f"{mu}x{L}: skipped (needs mu >= 1 and L >= 2)")
                continue
            gc.collect()
            if cuda:
                torch.cuda.empty_cache()
                need, free = 4 * L * 2 * mu * 4, torch.cuda.mem_get_info(dev)[0]
                if need > 0.7 * free:
                    print(f"{mu}x{L}: skipped (needs ~{need / 2**30:.1f} GiB, "
                          f"70% of free is {0.7 * free / 2**30:.1f} GiB)", flush=True)
                    continue
            step = make_step(mu, L, dev, ROULETTES[args.roulette])
            compiled = None
            for name in names:
                try:
                    fn = step
                    if "compile" in name:
                        if compiled is None:
                            torch.compiler.reset()  # drop the previous size's code
                            compiled = torch.compile(step, dynamic=False)
                        fn = compiled
                    times = run_variant(fn, "graph" in name, mu, L, args)
                except Exception as e:  # report the failing variant, keep going
                    msg = (str(e).strip().splitlines() or [""])[0][:160]
                    print(f"{mu}x{L} {name}: failed ({type(e).__name__}: {msg})", flush=True)
                else:
                    row = dict(mu=mu, L=L, variant=name, median_ms=statistics.median(times),
                               min_ms=min(times), reps=len(times))
                    rows.append(row)
                    print(f"{mu}x{L} {name}: median {row['median_ms']:.4f} ms, "
                          f"min {row['min_ms']:.4f} ms over {len(times)}", flush=True)
                finally:
                    gc.collect()
                    if cuda:
                        torch.cuda.empty_cache()
            if args.json:
                with open(args.json, "w") as fh:
                    json.dump(rows, fh, indent=2)

    # final table; * marks the fastest working variant per size (the baseline)
    fastest = {}
    for r in rows:
        key = (r["mu"], r["L"])
        if key not in fastest or r["median_ms"] < fastest[key]["median_ms"]:
            fastest[key] = r
    print(f"\n{'mu':>6} {'L':>8}  {'variant':<20} {'median ms':>11} {'min ms':>11} {'reps':>5}")
    for r in rows:
        mark = "*" if fastest[(r["mu"], r["L"])] is r else " "
        print(f"{r['mu']:>6} {r['L']:>8} {mark}{r['variant']:<20} "
              f"{r['median_ms']:>11.4f} {r['min_ms']:>11.4f} {r['reps']:>5}")
    print("* fastest working variant per size")
    if args.json:
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
