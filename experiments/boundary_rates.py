"""Boundary error rates FNB / FPB (dissertation §8.4, Table 8.4), from the error-rate runs.

The boundary rates are the FN / FP rates restricted to GT cells within one cell of a GT
safe/unsafe boundary (:func:`safetymap.evaluation.boundary_mask`); every error-rate task
already keeps their counts (``n_fnb``, ``n_gt_unsafe_b``, ...), so this experiment reads
the error-rate sweep's ``results.jsonl`` (``sweep_dir``, default the sibling folder
``<out>/../error-rates``) and runs whatever tasks of that sweep are missing there.

``summary.json`` carries the measured rates in the form the flip simulation
(:mod:`experiments.path_safety`, ``rates_file=``) reads: a top-level ``"rates"`` list of
``{"label", "method", "fn_rate", "fp_rate", "fnb_rate", "fpb_rate"}`` (fractions, mean
over scenes), one per row of Table 8.4 (CS+DA+PF cmin 5, CS+OG+PF decr -1 and -3), so

    safetymap experiment path-safety --param rates_file=experiments_out/boundary-rates/summary.json

adds the nine "measured" rows to Tables 8.5 / 8.6. ``"all_rates"`` has the same for
every variant of the sweep.

Choice: Table 8.4's rates are read as averages over the datasets like Tables 8.1 / 8.2
(its FN / FP columns equal those tables' averages); the pooled rates (all frames of all
scenes summed) are reported beside them.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

NAME = "boundary-rates"

#: Table 8.4 (percent): variant label -> (FN, FNB, FP, FPB).
DISSERTATION: dict[str, tuple[float, float, float, float]] = {
    "cs+da+pf cmin=5": (1.4, 6.9, 15.6, 67.2),
    "cs+og+pf decr=-1": (3.0, 9.9, 9.3, 53.7),
    "cs+og+pf decr=-3": (8.5, 21.6, 6.2, 38.4),
}

RATES = ("fn_rate", "fnb_rate", "fp_rate", "fpb_rate")


def summarise(records: list[dict], variants: list[dict]) -> dict[str, Any]:
    """Rows of Table 8.4 for every variant: mean ± std over scenes and pooled rates of
    FN, FNB, FP, FPB (fractions), the dissertation's row (percent) when it has one, and
    the ratios FNB/FN and FPB/FP (§8.4: "2-5 times", "4-6 times")."""
    from experiments.error_rates import per_scene_rates, pooled_rates
    from safetymap.evaluation import jsonable, mean_std

    ps = per_scene_rates(records)
    table = []
    for v in variants:
        sc = ps.get(v["label"])
        if not sc:
            continue
        ms = mean_std(list(sc.values()), keys=RATES)
        pooled = pooled_rates(sc)
        d = DISSERTATION.get(v["label"])

        def ratio(a, b):
            return a / b if (a is not None and b not in (None, 0)) else None

        table.append(jsonable({
            "label": v["label"], "method": v["method"], "param": v["param"],
            "value": v["value"], "mean_std": ms,
            "pooled": {k: pooled[k] for k in RATES},
            "fnb_over_fn": ratio(ms["fnb_rate"]["mean"], ms["fn_rate"]["mean"]),
            "fpb_over_fp": ratio(ms["fpb_rate"]["mean"], ms["fp_rate"]["mean"]),
            "per_scene": {s: {k: r[k] for k in RATES} for s, r in sc.items()},
            "dissertation": None if d is None else dict(zip(("fn", "fnb", "fp", "fpb"), d,
                                                            strict=True)),
        }))

    def rate_obj(row):
        ms = row["mean_std"]
        return {"label": f"{row['label']} (measured)", "method": row["method"],
                **{k: ms[k]["mean"] for k in RATES}}

    def valid(row):
        return all(row["mean_std"][k]["mean"] is not None for k in ("fnb_rate", "fpb_rate"))

    all_rates = [rate_obj(r) for r in table if valid(r)]
    order = list(DISSERTATION)
    main = sorted((rate_obj(r) for r in table if valid(r) and r["label"] in DISSERTATION),
                  key=lambda a: order.index(a["label"].replace(" (measured)", "")))
    return {"table": table, "rates": main or all_rates[:3], "all_rates": all_rates}


def markdown(summary: dict[str, Any]) -> str:
    from experiments.report import markdown_table

    def pct(ms):
        m = ms.get("mean")
        return "–" if m is None else f"{100 * m:.1f} ± {100 * ms['std']:.1f}"

    head = ["Algorithm", "FN", "diss. FN", "FNB", "diss. FNB", "FP", "diss. FP", "FPB",
            "diss. FPB", "FNB/FN", "FPB/FP"]
    body = []
    rows = sorted(summary["table"], key=lambda r: (r["label"] not in DISSERTATION, r["label"]))
    for r in rows:
        d = r.get("dissertation") or {}
        ms = r["mean_std"]
        body.append([r["label"].upper().replace("DECR", "decr").replace("CMIN", "cmin"),
                     pct(ms["fn_rate"]), d.get("fn"), pct(ms["fnb_rate"]), d.get("fnb"),
                     pct(ms["fp_rate"]), d.get("fp"), pct(ms["fpb_rate"]), d.get("fpb"),
                     r["fnb_over_fn"], r["fpb_over_fp"]])
    pooled = [[r["label"], *(r["pooled"][k] * 100 if r["pooled"][k] is not None else None
                            for k in RATES)] for r in rows]
    return "\n".join([
        "# Boundary error rates (dissertation §8.4, Table 8.4)\n",
        f"From the error-rate sweep in `{summary['sweep_dir']}` ({len(summary['scenes'])} scenes, "
        f"{summary['frames']} frames per drive, every {summary['stride']}. processed, "
        f"{summary['width']}x{summary['height']}). Percent, mean ± std over scenes; the "
        "dissertation's value in the adjacent column. Boundary = GT cells within one cell "
        "(8-neighbourhood) of a GT safe/unsafe boundary.\n",
        markdown_table(head, body, digits=1),
        "\n## Pooled over all frames of all scenes (percent)\n",
        markdown_table(["Variant", "FN", "FNB", "FP", "FPB"], pooled, digits=1),
        "\nThe `rates` list of `summary.json` feeds `safetymap experiment path-safety "
        "--param rates_file=.../summary.json`.\n",
    ])


def plot(summary: dict[str, Any], path: Path) -> Path:
    from experiments.report import grouped_bars

    rows = summary["table"]
    labels = [r["label"] for r in rows]

    def col(k):
        return [100 * (r["mean_std"][k]["mean"] if r["mean_std"][k]["mean"] is not None
                       else float("nan")) for r in rows]

    return grouped_bars(path, labels, {"FN": col("fn_rate"), "FNB": col("fnb_rate"),
                                       "FP": col("fp_rate"), "FPB": col("fpb_rate")},
                        ylabel="% (mean over scenes)",
                        title="Whole-map vs boundary error rates (Table 8.4)")


def copy_records(records: list[dict], out_dir: Path) -> Path:
    """``out_dir/results.jsonl``: the sweep records this experiment used (atomic)."""
    import json

    from experiments.runner import RESULTS
    from safetygrid.io import atomic_write_text

    text = "".join(json.dumps(r, sort_keys=True) + "\n" for r in records)
    return atomic_write_text(Path(out_dir) / RESULTS, text)


def run(out_dir: Path, *, backend: str = "local", quick: bool = False,
        address: str | None = None, workers: int | None = None,
        sweep_dir: str | None = None, methods: list[str] | None = None,
        scene_names: list[str] | None = None, frames: int | None = None,
        width: int | None = None, height: int | None = None, stride: int | None = None,
        seed: int = 0, progress: bool = True) -> dict[str, Any]:
    """Table 8.4 from the error-rate sweep (run or resumed in ``sweep_dir``, default
    ``<out_dir>/../error-rates``); writes ``summary.json``, ``table.md`` and
    ``boundary_rates.png`` into ``out_dir``. Settings as :func:`experiments.error_rates.run`
    (``quick`` picks its quick sweep)."""
    from experiments import error_rates as er
    from experiments.report import write_markdown, write_summary

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    sdir = Path(sweep_dir) if sweep_dir else er.default_sweep_dir(out_dir)
    t0 = time.perf_counter()
    sw = er.reuse_or_run_sweep(sdir, quick=quick, scene_names=scene_names, frames=frames,
                               width=width, height=height, stride=stride, seed=seed,
                               backend=backend, workers=workers, address=address,
                               progress=progress, desc=NAME, check_methods=methods)
    records = sw["records"]
    summary = summarise(records, sw["variants"])
    summary.update({"experiment": NAME, "sweep_dir": str(sdir), "reused_sweep": sw["reused"],
                    "scenes": sw["scenes"], "seed": seed, "quick": quick, "backend": backend,
                    "elapsed_s": (time.perf_counter() - t0) if sw["reused"]
                    else sw["sweep_elapsed_s"], **sw["settings"]})
    copy_records(records, out_dir)
    write_summary(out_dir, summary)
    write_markdown(out_dir / "table.md", markdown(summary))
    plot(summary, out_dir / "boundary_rates.png")
    return summary
