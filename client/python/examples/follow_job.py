"""Submits a small job to evod, follows it to its end printing its progress, then plots its history with
matplotlib when it is installed (to a PNG), else prints it as a table (docs/PYTHON.md).

    PYTHONPATH=build/client/python python3 client/python/examples/follow_job.py --preset sphere --generations 50
"""

import argparse
import sys

import evo_client


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--server", help="evod's address (default: $EVO_SERVER, else 127.0.0.1:7433)")
    parser.add_argument("--preset", default="sphere", choices=evo_client.presets(), help="the job (default: sphere)")
    parser.add_argument("--generations", type=int, default=50, help="its budget (default: 50)")
    parser.add_argument("--every", type=int, default=10, help="print every Nth generation (default: 10)")
    parser.add_argument("--plot", default="history.png", help="where the plot goes (default: history.png)")
    parser.add_argument("--no-plot", action="store_true", help="print the history as a table, even with matplotlib")
    args = parser.parse_args()

    with evo_client.connect(args.server) as evo:
        try:
            job = evo.submit(preset=args.preset, overrides={"budget": {"generations": args.generations}})
            print(f"submitted {job.id} ({args.preset}, {job.generations_budget} generations)")
            for report in evo.watch(job.id):
                if report.generation % args.every == 0 or report.generation == job.generations_budget:
                    print(f"gen {report.generation:5d}/{job.generations_budget}  best {report.best_ever:.6g}  "
                          f"mean {report.mean:.6g}  {report.elapsed_seconds:.1f} s", flush=True)
            job = evo.get(job.id)
            print(f"{job.id} {evo_client.state_name(job.state)} ({job.message})")
            rows = evo.history(job.id)
        except evo_client.EvoError as e:
            sys.exit(f"follow_job: {e}")

    plt = None
    if not args.no_plot:
        try:
            import matplotlib

            matplotlib.use("Agg")  # a file, with or without a display
            import matplotlib.pyplot as plt
        except ImportError:
            print("matplotlib is not installed: the history as a table")
    if plt is not None:
        generations = [row["generation"] for row in rows]
        plt.plot(generations, [row["best_ever"] for row in rows], label="best ever")
        plt.plot(generations, [row["max"] for row in rows], label="best of the generation")
        plt.plot(generations, [row["mean"] for row in rows], label="mean")
        plt.xlabel("generation")
        plt.ylabel("fitness")
        plt.title(f"{job.id} ({args.preset})")
        plt.legend()
        plt.savefig(args.plot)
        print(f"plot: {args.plot}")
    else:
        print(f"{'generation':>10} {'max':>12} {'mean':>12} {'best ever':>12}")
        for row in rows:
            print(f"{row['generation']:>10} {row['max']:>12.6g} {row['mean']:>12.6g} {row['best_ever']:>12.6g}")


if __name__ == "__main__":
    main()
