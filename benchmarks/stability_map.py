"""Stability map of the stepping solver across the physical envelope.

Run:  python benchmarks/stability_map.py [--nodes 200] [--rtol 1e-6] [--out docs/stability_map.png]
      [--quick] [--accuracy 0.1]

``--accuracy A`` (nm at the Fig. 4b gap h0 = 1974 nm): accuracy-driven numerics instead of a
fixed grid: every case runs with ``numerics.accuracy = A h0 / 1974 nm`` and a contact
zone of 500 nm h0 / 1974 nm (both scaled with h0, as atol is), on the grid and rtol the plan's
pilot pair chooses.

Sweeps (each run: the stepping solver through ``tests/stress/envelope.py::run_case``, which
checks finite outputs, ``min h + h_s > 0`` before a reported contact, fluid volume, bounded
work and a reproducible step sequence; see that module):

* ``T x kappa``: T = delta/sqrt(R h0) from 1e-3 to 1e3 (13 values and T = 0.015, which the
  full layered kernel refuses: r_max/delta = 656 > ~560) plus the half-space and the rigid
  wall, kappa from 1e-8 to 10 (10 values); Fig. 4b otherwise (beta = 7.55, hs/h0 = 0.0177,
  nu = 1/2), approach to V t = 2 h0;
* ``beta x hs``: beta from 1e-3 to 1e4 plus k = inf (prescribed motion), hs/h0 in
  {0, 1e-3, 1e-2, 0.1, 0.5}; layered and half-space;
* ``V x h0`` (physical): the Fig. 4b apparatus and coating at V = 1 nm/s .. 100 um/s and
  h0 = 50 nm .. 50 um (the groups follow: kappa up to 1e2, beta down to 1e-4);
* ``nu``: nu in {0, 0.3, 0.49, 0.5} x {T = 0.03, 0.278, 3, half-space} x kappa in {1e-4, 1e-2, 1};
* ``k = inf``: prescribed motion to V t = 2 h0 (past the rigid contact time) into coatings of
  kappa 1e-8 .. 1 without slip (and the half-space with hs/h0 = 0.0177): the singular regime
  where the run may end with a clear solver error at a sub-nanometre film;
* ``protocols``: approach, retraction, approach-retract cycles, a motor stop at t = 0 and a
  one-hour hold, x {layered, half-space, rigid} x beta in {1e-3, 7.55, 1e4, inf}.

Writes the figure (status and step count of every run, wall time) and prints a table of run
time and step count per sweep plus every run that was refused, failed or violated an invariant.
The README section "Stability envelope" quotes the summary table of the committed run.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections import Counter
from dataclasses import replace
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "stress"))

from doc_page import captured, write_section  # noqa: E402  (benchmarks/ is sys.path[0])
from envelope import FIG4B, Case, Outcome, run_case  # noqa: E402

STATUS_ORDER = ("ok", "contact", "refused", "solver_error", "step_limit", "wall_limit",
                "violation")


def physical(base: Case, V: float, h0: float) -> Case:
    """The Fig. 4b apparatus and coating (delta 54 um, E 1.05 MPa, k 165.3 N/m, h_s 35 nm)
    at speed V and starting gap h0: the groups follow."""
    T = 54e-6 / math.sqrt(FIG4B["R"] * h0)
    kappa = FIG4B["kappa"] * (V / FIG4B["V"]) * (FIG4B["h0"] / h0) ** 2.5
    beta = FIG4B["beta"] * (FIG4B["V"] / V) * (h0 / FIG4B["h0"]) ** 2
    return replace(base, V=V, h0=h0, T=T, kappa=kappa, beta=beta, hs_hat=35e-9 / h0)


def sweeps(base: Case, quick: bool = False) -> dict[str, dict]:
    """``{name: {"axes": (x label, x values, y label, y values) or None, "cases": [...]}}``;
    2-D sweeps list their cases row-major (y outer, x inner)."""
    n = (lambda full, small: small) if quick else (lambda full, small: full)
    # + T = 0.015: r_max/delta = 656 > ~560 with T > 0.01, refused (cost bound of the kernel)
    Ts = sorted([*np.logspace(-3, 3, n(13, 4)), 0.015])
    kappas = list(np.logspace(-8, 1, n(10, 3)))
    out: dict[str, dict] = {}

    cols = [("layered", T) for T in Ts] + [("half_space", None), ("rigid", None)]
    cases = [replace(base, model=m, T=T if T is not None else base.T, kappa=k)
             for k in kappas for m, T in cols]
    out["T x kappa"] = {"axes": ("T", [f"{T:.2g}" for T in Ts] + ["HS", "rigid"],
                                 "kappa", [f"{k:.0e}" for k in kappas]), "cases": cases}

    betas = [None] + list(np.logspace(-3, 4, n(8, 3)))
    hss = [0.0, 1e-3, 1e-2, 0.1, 0.5] if not quick else [0.0, 0.5]
    cases = [replace(base, model=m, beta=b, hs_hat=h) for m in ("layered", "half_space")
             for h in hss for b in betas]
    out["beta x hs"] = {"axes": ("beta", ["inf"] + [f"{b:.0e}" for b in betas[1:]],
                                 "model, hs/h0", [f"{m[:2]} {h:g}" for m in ("LA", "HS")
                                                  for h in hss]), "cases": cases}

    Vs = list(np.logspace(-9, -4, n(6, 2)))
    h0s = list(np.geomspace(5e-8, 5e-5, n(7, 3)))
    cases = [physical(base, V, h0) for h0 in h0s for V in Vs]
    out["V x h0"] = {"axes": ("V (m/s)", [f"{V:.0e}" for V in Vs], "h0 (m)",
                              [f"{h:.1e}" for h in h0s]), "cases": cases}

    nus = [0.0, 0.3, 0.49, 0.5]
    models = [("layered", 0.03), ("layered", 0.278), ("layered", 3.0), ("half_space", None)]
    kps = [1e-4, 1e-2, 1.0] if not quick else [1e-2]
    cases = [replace(base, model=m, T=T if T else base.T, nu=nu, kappa=k)
             for m, T in models for k in kps for nu in nus]
    out["nu"] = {"axes": ("nu", [f"{nu:g}" for nu in nus], "model, kappa",
                          [f"{'HS' if T is None else f'T={T:g}'} k={k:.0e}" for _, T in models
                           for k in kps]), "cases": cases}

    protocols = ["approach", "retract", "cycle", "stop0", "hold"]
    pbetas = [1e-3, 7.55, 1e4, None]
    rows = [(m, b) for m in ("layered", "half_space", "rigid") for b in pbetas]
    cases = [replace(base, model=m, beta=b, protocol=p, hold_seconds=3600.0)
             for m, b in rows for p in protocols]
    kk = list(np.logspace(-8, 0, n(5, 2)))
    rows2 = [("half_space", None, 0.0), ("layered", 0.278, 0.0), ("layered", 1e-3, 0.0),
             ("layered", 1e3, 0.0), ("half_space", None, 35e-9 / 1974e-9)]
    out["k = inf"] = {"axes": ("kappa", [f"{k:.0e}" for k in kk], "model, hs/h0",
                               [f"{'HS' if T is None else f'T={T:g}'} hs={h:.2g}"
                                for _, T, h in rows2]),
                      "cases": [replace(base, model=m, T=T if T else base.T, hs_hat=h,
                                        kappa=k, beta=None, end_tau=2.0)
                                for m, T, h in rows2 for k in kk]}
    out["protocols"] = {"axes": ("protocol", protocols, "model, beta",
                                 [f"{m[:2].upper()} {'inf' if b is None else f'{b:g}'}"
                                  for m, b in rows]), "cases": cases}
    return out


def _quantiles(values) -> str:
    v = np.asarray(values, float)
    if v.size == 0:
        return "-"
    return f"{np.median(v):.3g} / {v.max():.3g}"


def summarise(results: dict[str, list[Outcome]]) -> str:
    """Markdown table: per sweep, runs and outcomes, wall time and steps (median / max)."""
    lines = ["| sweep | runs | ok | contact | refused | clear errors | violations | "
             "wall time per run, s (median / max) | accepted steps (median / max) | "
             "rejected (max) | volume error / rtol (max) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    total = Counter()
    all_out: list[Outcome] = []
    for name, outs in results.items():
        c = Counter(o.status for o in outs)
        total.update(c)
        all_out += outs
        lines.append(_row(name, outs, c))
    lines.append(_row("**all**", all_out, total))
    return "\n".join(lines)


def _row(name: str, outs: list[Outcome], c: Counter) -> str:
    ran = [o for o in outs if o.status != "refused"]
    # per unit of the rtol the run used (the plan's, for accuracy-driven numerics)
    vol = [o.volume_error / (o.rtol if math.isfinite(o.rtol) else o.case.rtol) for o in ran
           if math.isfinite(o.volume_error)]
    clear_err = c["solver_error"] + c["step_limit"] + c["wall_limit"]
    return (f"| {name} | {len(outs)} | {c['ok']} | {c['contact']} | {c['refused']} | "
            f"{clear_err} | {c['violation']} | {_quantiles([o.wall for o in ran])} | "
            f"{_quantiles([o.steps for o in ran])} | "
            f"{max((o.rejected for o in ran), default=0)} | "
            f"{max(vol, default=float('nan')):.3g} |")


def grid_table(name: str, spec: dict, outs: list[Outcome], what: str) -> str:
    xl, xs, yl, ys = spec["axes"]
    width = max(7, *(len(x) for x in xs))
    head = f"{yl:>16s} | " + " ".join(f"{x:>{width}s}" for x in xs)
    lines = [f"{name}: {what} ({yl} down, {xl} across; R refused, E clear error, V violation)",
             head, "-" * len(head)]
    for j, y in enumerate(ys):
        cells = []
        for i in range(len(xs)):
            o = outs[j * len(xs) + i]
            if o.status == "refused":
                cells.append("R")
            elif o.status == "violation":
                cells.append("V")
            elif o.status in ("solver_error", "step_limit", "wall_limit"):
                cells.append(f"E{o.steps}" if what == "steps" else f"E{o.wall:.2f}")
            else:
                cells.append(f"{o.steps}" if what == "steps" else f"{o.wall:.2f}")
        lines.append(f"{y:>16s} | " + " ".join(f"{c:>{width}s}" for c in cells))
    return "\n".join(lines)


def plot(specs: dict[str, dict], results: dict[str, list[Outcome]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    names = list(specs)
    fig, axes = plt.subplots(2, 4, figsize=(22, 10.5), constrained_layout=True)
    norm = LogNorm(vmin=10, vmax=max(10 * 1.01, max(o.steps for outs in results.values()
                                                      for o in outs) or 11))
    im = None
    for ax, name in zip(axes.flat, names, strict=False):
        xl, xs, yl, ys = specs[name]["axes"]
        outs = results[name]
        steps = np.full((len(ys), len(xs)), np.nan)
        for j in range(len(ys)):
            for i in range(len(xs)):
                o = outs[j * len(xs) + i]
                if o.status != "refused" and o.steps > 0:
                    steps[j, i] = o.steps
        im = ax.imshow(steps, origin="lower", aspect="auto", cmap="viridis", norm=norm)
        for j in range(len(ys)):
            for i in range(len(xs)):
                o = outs[j * len(xs) + i]
                mark = {"contact": ("o", "white"), "refused": ("s", "tab:gray"),
                        "solver_error": ("x", "tab:red"), "step_limit": ("x", "tab:red"),
                        "wall_limit": ("x", "tab:red"), "violation": ("*", "magenta")
                        }.get(o.status)
                if mark:
                    ax.plot(i, j, marker=mark[0], color=mark[1], ms=7, mew=1.5,
                            mfc="none" if mark[0] == "o" else mark[1])
                if o.status in ("ok", "contact") and o.steps == 0:
                    ax.text(i, j, "alg.", ha="center", va="center", fontsize=6)
        ax.set_xticks(range(len(xs)), xs, rotation=60, fontsize=7)
        ax.set_yticks(range(len(ys)), ys, fontsize=7)
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.set_title(f"{name}: accepted steps", fontsize=10)
    ax = axes.flat[len(names)]
    for k, name in enumerate(names):
        walls = [o.wall for o in results[name] if o.status != "refused"]
        ax.scatter(np.full(len(walls), k) + np.linspace(-0.3, 0.3, len(walls)), walls, s=8)
    ax.set_yscale("log")
    ax.set_xticks(range(len(names)), names, rotation=20, fontsize=8)
    ax.set_ylabel("wall time per run (s), incl. the second pass of the volume check")
    ax.set_title("wall time", fontsize=10)
    if im is not None:
        fig.colorbar(im, ax=axes.ravel().tolist(), shrink=0.6, label="accepted steps")
    from matplotlib.lines import Line2D

    legend = [Line2D([], [], marker="o", color="k", mfc="none", ls="", label="contact event"),
              Line2D([], [], marker="s", color="tab:gray", ls="", label="refused (named)"),
              Line2D([], [], marker="x", color="tab:red", ls="", label="clear solver error"),
              Line2D([], [], marker="*", color="magenta", ls="", label="invariant violated")]
    fig.legend(handles=legend, loc="lower right", fontsize=8)
    fig.suptitle("Stability map of the stepping solver (no mark: ran to the end cleanly; "
                 "'alg.': rigid wall with k = inf, no time steps)")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv=None) -> int:
    """Run the map and write its section of docs/performance/stability_map.md."""
    with captured() as out:
        status, args = _run(argv)
    if not args.quick and args.page:
        kind = "accuracy" if args.accuracy is not None else "fixed"
        command = "python benchmarks/stability_map.py" + (
            f" --accuracy {args.accuracy:g}" if args.accuracy is not None else "")
        figure = "../" + Path(args.out).name if Path(args.out).parent == ROOT / "docs" else None
        page = write_section("stability_map.md", f"stability_map.py ({kind} numerics)",
                             command, out.getvalue(), figure=figure)
        print(f"wrote {page}")
    return status


def _run(argv=None) -> tuple[int, argparse.Namespace]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nodes", type=int, default=200, help="radial nodes (default 200)")
    parser.add_argument("--rtol", type=float, default=1e-6, help="rtol (default 1e-6; atol "
                        "= 0.5 rtol h0)")
    parser.add_argument("--wall-limit", type=float, default=60.0)
    parser.add_argument("--out", default=str(ROOT / "docs" / "stability_map.png"))
    parser.add_argument("--quick", action="store_true", help="a few points per axis")
    parser.add_argument("--accuracy", type=float, default=None,
                        help="nm at h0 = 1974 nm: accuracy-driven numerics (scaled with h0)")
    parser.add_argument("--no-page", dest="page", action="store_false",
                        help="do not rewrite docs/performance/stability_map.md (--quick never "
                             "does)")
    args = parser.parse_args(argv)
    base = Case(nodes=args.nodes, rtol=args.rtol)
    if args.accuracy is not None:
        base = replace(base, accuracy_hat=args.accuracy * 1e-9 / FIG4B["h0"])
    specs = sweeps(base, args.quick)
    results: dict[str, list[Outcome]] = {}
    t0 = time.perf_counter()
    for name, spec in specs.items():
        outs = []
        for case in spec["cases"]:
            outs.append(run_case(case, wall_limit=args.wall_limit))
        results[name] = outs
        print(f"# {name}: {len(outs)} runs, {time.perf_counter() - t0:.0f} s so far",
              flush=True)
    print()
    if args.accuracy is None:
        numerics = f"{args.nodes} radial nodes, rtol {args.rtol:g}, atol = 0.5 rtol h0"
    else:
        outs = [o for v in results.values() for o in v if o.nodes]
        numerics = (f"accuracy {args.accuracy:g} nm x h0/1974 nm (planned: "
                    f"{min(o.nodes for o in outs)}-{max(o.nodes for o in outs)} nodes, rtol "
                    f"{min(o.rtol for o in outs):.2g}-{max(o.rtol for o in outs):.2g})")
    print(f"Stability map: {sum(len(v) for v in results.values())} runs, {numerics}, "
          f"total {time.perf_counter() - t0:.0f} s\n")
    print(summarise(results))
    print()
    for name, spec in specs.items():
        for what in ("steps", "wall time (s)"):
            print(grid_table(name, spec, results[name], "steps" if what == "steps"
                             else "wall"))
            print()
    notable = [o for outs in results.values() for o in outs
               if o.status not in ("ok", "contact")]
    print(f"Runs that did not end cleanly ({len(notable)}):")
    for o in notable:
        extra = (f" [film at error {o.gap_at_error:.2g} h0]"
                 if math.isfinite(o.gap_at_error) else "")
        print(f"  {o.status:12s} {o.case.label()}: {o.message[:160]}{extra}")
    plot(specs, results, Path(args.out))
    print(f"\nwrote {args.out}")
    return (1 if any(o.status == "violation" for o in notable) else 0), args


if __name__ == "__main__":
    sys.exit(main())
