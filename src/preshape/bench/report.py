"""The benchmark's report: a summary (JSON), a Markdown page and PNG plots."""

from __future__ import annotations

import itertools
import json
import re
from pathlib import Path
from typing import Any

import numpy as np

from preshape.bench.run import VARIANTS

SKIP_RULE = (
    "An object is skipped when its scan is wider at its narrowest (rotating calipers on the "
    "points seen from above) than the hand can span (the widest MANIPULATION aperture between "
    "thumb and finger tip surfaces), or lower than the lowest aperture plane the tips can "
    "take (a tip radius and the ground clearance above the ground, less the half-thickness "
    "of the slab that cuts the features: no strategy's tips can reach it); the planner "
    "refuses such objects."
)
_SET = re.compile(r"; (?=thumb \d+, fingers \d+\+\d+: )")
#: Edges (m) of the wrist-error bins, by the error's largest component.
ERROR_BINS = (0.0, 0.0025, 0.005, 0.0075, 0.01)


def _rate(held: list[bool]) -> float | None:
    return sum(held) / len(held) if held else None


def _all_six(trials: list[dict[str, Any]]) -> list[bool]:
    """Whether each trial that has a gravity test held in all six directions."""
    return [all(t["gravity"].values()) for t in trials if t.get("gravity") is not None]


def _variants(records: list[dict[str, Any]], wrist_error: float) -> dict[str, Any]:
    variants: dict[str, Any] = {}
    for variant in VARIANTS:
        rows = [r for rec in records for r in rec["results"] if r["variant"] == variant]
        run = [r for r in rows if r["trials"]]
        zero = [r["trials"][0]["held"] for r in run]
        sampled = [t["held"] for r in run for t in r["trials"][1:]]
        attempts_sampled = sampled + [False] * sum(
            len(run[0]["trials"]) - 1 if run else 0 for r in rows if not r["trials"]
        )
        # The gravity test: a trial passes when it held in all six directions (a trial that
        # did not hold the lift fails all six); trials recorded without it are left out.
        gravity_zero = _all_six([r["trials"][0] for r in run])
        gravity_sampled = _all_six([t for r in run for t in r["trials"][1:]])
        errors = np.array([np.max(np.abs(t["wrist_error"])) for r in run for t in r["trials"][1:]])
        by_error = []
        for lo, hi in itertools.pairwise(ERROR_BINS):
            scale = wrist_error / ERROR_BINS[-1]
            mask = (errors > lo * scale) & (errors <= hi * scale)
            by_error.append(
                {
                    "from": lo * scale,
                    "to": hi * scale,
                    "rate": _rate([h for h, m in zip(sampled, mask, strict=True) if m]),
                }
            )
        variants[variant] = {
            "attempts": len(rows),
            "planned": len(run),
            "zero_error": _rate(zero),
            "sampled": _rate(sampled),
            "sampled_all_attempts": _rate(attempts_sampled),
            "gravity_zero_error": _rate(gravity_zero),
            "gravity_sampled": _rate(gravity_sampled),
            "by_error": by_error,
        }
    return variants


def _outcomes(records: list[dict[str, Any]]) -> dict[str, dict[str, dict[str, Any]]]:
    """The planned variant per object and task: the strategy with its held and sampled trial
    counts, or, where no grasp was planned, the reason (that of the first set that failed,
    the rest being in the results file) and how many reasons it joined."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for rec in records:
        if rec["skipped"]:
            continue
        for r in rec["results"]:
            if r["variant"] != "planned":
                continue
            if r["trials"]:
                sampled = r["trials"][1:]
                entry = {
                    "strategy": r["strategy"],
                    "held": sum(t["held"] for t in sampled),
                    "trials": len(sampled),
                }
            else:
                # A plan's reason gives each failed set's, "thumb 0, fingers 1+1: ...", after
                # "; " (which a set's own reason also holds, between its trajectories).
                sets = _SET.split(r["reason"])
                entry = {"reason": sets[0], "sets": len(sets)}
            out.setdefault(rec["object"], {})[r["task"]] = entry
    return out


def _ceiling(variant: dict[str, Any]) -> float | None:
    """The share of all attempts that would hold under error if every planned one held."""
    if not variant["attempts"]:
        return None
    return float(variant["planned"] / variant["attempts"])


def summarise(records: list[dict[str, Any]], *, wrist_error: float) -> dict[str, Any]:
    """Success rates per variant (at zero error, and under the sampled errors, of the grasps
    planned and of all object-task attempts counting "no grasp" as a failure), against the
    wrist error, for all objects and per group; per strategy; the planned variant's outcome
    per object and task (``outcomes``) and the rate under error of all attempts were every
    planned one to hold (``ceiling``); and the objects skipped, minimum friction values and
    stage times."""
    groups = sorted({rec.get("group", "mesh") for rec in records})
    variants = _variants(records, wrist_error)
    strategies: dict[str, list[bool]] = {}
    for rec in records:
        for r in rec["results"]:
            if r["variant"] == "planned" and r["trials"]:
                strategies.setdefault(r["strategy"], []).extend(t["held"] for t in r["trials"][1:])
    seconds = [s for rec in records for s in rec.get("trial_seconds", [])]
    stages = ("sensing", "segmentation", "planning", "simulation")
    return {
        "objects": len(records),
        "skipped": {rec["object"]: rec["skipped"] for rec in records if rec["skipped"]},
        "skip_rule": SKIP_RULE,
        "variants": variants,
        "ceiling": _ceiling(variants["planned"]),
        "outcomes": _outcomes(records),
        "groups": {
            g: _variants([r for r in records if r.get("group", "mesh") == g], wrist_error)
            for g in groups
        },
        "strategies": {
            k: {"trials": len(v), "sampled": _rate(v)} for k, v in sorted(strategies.items())
        },
        "min_friction": [
            r["min_friction"]
            for rec in records
            for r in rec["results"]
            if r["variant"] == "planned"
            and r["min_friction"] is not None
            and np.isfinite(r["min_friction"])
        ],
        "trial_median_seconds": float(np.median(seconds)) if seconds else None,
        "stage_seconds": {s: sum(rec["timings"][s] for rec in records) for s in stages},
    }


def percent(value: float | None) -> str:
    """A rate as ``"12.3%"``, ``"-"`` for None."""
    return "-" if value is None else f"{value * 100:.1f}%"


def _markdown(summary: dict[str, Any], config: dict[str, Any]) -> str:
    mm = config["wrist_error"] * 1e3
    lines = [
        "# preshape benchmark",
        "",
        f"Objects: {summary['objects']} ({len(summary['skipped'])} skipped); tasks: "
        f"{', '.join(config['tasks'])}; {config['trials']} wrist errors per grasp in "
        f"±{mm:.0f} mm (seed {config['seed']}), plus one at zero error.",
        "",
        "| variant | attempts | planned | held at zero error | held under error (planned) "
        "| held under error (all attempts) | gravity, zero error | gravity, under error |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    tables = {"all": summary["variants"]}
    if len(summary["groups"]) > 1:
        tables.update(summary["groups"])
    for group, variants in tables.items():
        for name, v in variants.items():
            lines.append(
                f"| {name} ({group}) | {v['attempts']} | {v['planned']} | "
                f"{percent(v['zero_error'])} | {percent(v['sampled'])} | "
                f"{percent(v['sampled_all_attempts'])} | {percent(v['gravity_zero_error'])} | "
                f"{percent(v['gravity_sampled'])} |"
            )
    lines += [
        "",
        "Were every planned grasp to hold under error, the planned variant would hold "
        f"{percent(summary['ceiling'])} of all attempts: the attempts that plan nothing "
        "set that ceiling.",
    ]
    lines += ["", "| strategy | trials | held under error |", "| --- | --- | --- |"]
    for name, s in summary["strategies"].items():
        lines.append(f"| {name} | {s['trials']} | {percent(s['sampled'])} |")
    median = summary["trial_median_seconds"]
    lines += [
        "",
        f"Median time of one trial: {'-' if median is None else f'{median:.3f} s'}.",
        "Time per stage (s, all objects): "
        + ", ".join(f"{k} {v:.1f}" for k, v in summary["stage_seconds"].items())
        + ".",
        "",
        "Gravity: the share of trials that held the lift and then held with gravity turned "
        "to each of the six world directions (±x, ±y, ±z) in turn for 0.5 s.",
        "",
        f"Skip rule: {summary['skip_rule']}",
    ]
    lines += [f"- {name}: {why}" for name, why in summary["skipped"].items()]
    lines += _outcome_lines(summary["outcomes"], config["tasks"])
    lines += [
        "",
        "Plots: success_vs_error.png, success_by_strategy.png, min_friction.png, stage_times.png.",
    ]
    return "\n".join(lines) + "\n"


def _outcome_lines(outcomes: dict[str, dict[str, dict[str, Any]]], tasks: list[str]) -> list[str]:
    """The per-object table of the planned variant (held of the sampled trials, or "no
    grasp"), then why each attempt that planned nothing did not."""
    lines = [
        "",
        "Planned grasps per object, held under error:",
        "",
        "| object | " + " | ".join(tasks) + " |",
        "| --- |" + " --- |" * len(tasks),
    ]
    unplanned = []
    for name, by_task in outcomes.items():
        cells = []
        for task in tasks:
            entry = by_task.get(task)
            if entry is None:
                cells.append("-")
            elif "reason" in entry:
                cells.append("no grasp")
                more = f" (and {entry['sets'] - 1} more)" if entry["sets"] > 1 else ""
                unplanned.append(f"- {name}, {task}: {entry['reason']}{more}")
            else:
                cells.append(f"{entry['strategy']} {entry['held']}/{entry['trials']}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    if unplanned:
        lines += ["", "No grasp: the first failed set's reason (every one's is in results.jsonl):"]
        lines += unplanned
    return lines


def _plots(summary: dict[str, Any], folder: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for name, v in summary["variants"].items():
        # Zero error first, then the sampled errors binned by their largest component.
        centres = [0.0] + [(b["from"] + b["to"]) * 500 for b in v["by_error"]]
        rates = [
            np.nan if r is None else r * 100
            for r in [v["zero_error"]] + [b["rate"] for b in v["by_error"]]
        ]
        ax.plot(centres, rates, marker="o", label=name)
    ax.set(xlabel="largest wrist error component (mm)", ylabel="lift success (%)", ylim=(0, 105))
    ax.legend()
    fig.savefig(folder / "success_vs_error.png", dpi=100)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 4))
    names = list(summary["strategies"])
    ax.bar(names, [(summary["strategies"][n]["sampled"] or 0.0) * 100 for n in names])
    ax.set(ylabel="lift success under error (%)", ylim=(0, 105))
    ax.tick_params(axis="x", labelrotation=30)
    fig.tight_layout()
    fig.savefig(folder / "success_by_strategy.png", dpi=100)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.hist(summary["min_friction"], bins=20, range=(0.0, 1.0))
    ax.set(xlabel="minimum friction coefficient of the best grasp", ylabel="grasps")
    fig.savefig(folder / "min_friction.png", dpi=100)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 4))
    stages = summary["stage_seconds"]
    ax.bar(list(stages), list(stages.values()))
    ax.set(ylabel="time, all objects (s)")
    fig.savefig(folder / "stage_times.png", dpi=100)
    plt.close(fig)


def write_report(
    records: list[dict[str, Any]], config: dict[str, Any], folder: str | Path
) -> dict[str, Any]:
    """Write ``report.json``, ``report.md`` and the four PNG plots into ``folder``; return the
    summary."""
    out = Path(folder)
    summary = summarise(records, wrist_error=config["wrist_error"])
    (out / "report.json").write_text(
        json.dumps({"config": config, **summary}, indent=1), encoding="utf-8"
    )
    (out / "report.md").write_text(_markdown(summary, config), encoding="utf-8")
    _plots(summary, out)
    return summary
