"""Running the benchmark: one object at a time, results appended as JSON lines, resumable."""

from __future__ import annotations

import json
import math
import time
import zlib
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from preshape.bench.naive import naive_grasp
from preshape.bench.objects import BenchObject
from preshape.errors import OutOfReachError, PlanningError, SimError
from preshape.files import parse_json, read_json
from preshape.hand import load_hand
from preshape.planning import Plan, PlanOptions, Prepared, plan, prepare
from preshape.sensing.fusion import TABLE_HEIGHT, fuse
from preshape.sensing.striper import scan_mesh
from preshape.sim import (
    PlannedGrasp,
    grasp_from_plan,
    make_object,
    make_simulation,
    run_trial,
    sample_wrist_errors,
)

#: The planned strategies and the ablations, in report order.
VARIANTS = ("planned", "no-expansion", "proximal", "distal", "naive")
RESULTS = "results.jsonl"


@dataclass(frozen=True)
class BenchConfig:
    """What a run does: ``tasks`` planned per object, ``trials`` sampled wrist errors per grasp
    (plus one at zero error) uniform in ±``wrist_error`` m, ``seed`` of the errors, ``hand``
    name or file."""

    tasks: tuple[str, ...] = ("precision", "lateral", "manipulation")
    trials: int = 10
    wrist_error: float = 0.01
    seed: int = 0
    hand: str = "paper"


def _object_seed(seed: int, name: str) -> int:
    # The errors of an object depend on its name, not on the order or process it ran in.
    return (seed * 1_000_003 + zlib.crc32(name.encode())) % 2**32


def _trials(
    sim: Any, grasp: PlannedGrasp, errors: np.ndarray
) -> tuple[list[dict[str, Any]], list[float]]:
    rows, seconds = [], []
    for e in errors:
        start = time.perf_counter()
        t = run_trial(sim, grasp, wrist_error=e, gravity=True)
        seconds.append(time.perf_counter() - start)
        rows.append(t.to_dict())
    return rows, seconds


def run_object(obj: BenchObject, config: BenchConfig) -> dict[str, Any]:
    """Scan ``obj`` with the two default views, plan each task (and the PROXIMAL-always and
    DISTAL-always ablations), and run every grasp, its preshape unexpanded, and the naive
    baseline at zero wrist error and under ``config.trials`` errors, each trial that held
    followed by the six-direction gravity test.

    Returns the object's JSON record: ``object``, ``group``, ``skipped`` (a reason, or
    None), ``results`` (one per task and variant: ``task``, ``variant``, ``strategy``,
    ``reason`` when nothing was planned, ``min_friction``, ``trials``: each a
    :meth:`~preshape.sim.TrialResult.to_dict`), ``timings`` (s per
    stage) and ``trial_seconds`` (the time of every trial)."""
    hand = load_hand(config.hand)
    timings = {"sensing": 0.0, "segmentation": 0.0, "planning": 0.0, "simulation": 0.0}
    start = time.perf_counter()
    scans = scan_mesh(obj.mesh, source=obj.name)
    timings["sensing"] = time.perf_counter() - start
    sim_object = make_object(
        obj.mesh,
        name=obj.name,
        T_world_object=scans.T_world_object,
        mass=obj.mass,
        collision=obj.collision,
    )
    sim = make_simulation(hand, sim_object)
    errors = np.vstack(
        [
            np.zeros((1, 3)),
            sample_wrist_errors(
                config.wrist_error, config.trials, seed=_object_seed(config.seed, obj.name)
            ),
        ]
    )
    record: dict[str, Any] = {
        "object": obj.name,
        "group": obj.group,
        "skipped": None,
        "results": [],
        "timings": timings,
    }
    seconds: list[float] = []

    def execute(task: str, variant: str, grasp: PlannedGrasp, quality: float | None) -> None:
        began = time.perf_counter()
        rows, took = _trials(sim, grasp, errors)
        timings["simulation"] += time.perf_counter() - began
        seconds.extend(took)
        record["results"].append(
            {
                "task": task,
                "variant": variant,
                "strategy": grasp.strategy,
                "reason": "",
                # A plan file's number: null where no friction holds the grasp.
                "min_friction": None if quality is None or math.isinf(quality) else quality,
                "trials": rows,
            }
        )

    prepared: Prepared | None = None
    try:
        prepared = prepare(scans)
        timings["segmentation"] += prepared.segmentation
    except PlanningError as error:
        # A scan the planner refuses (e.g. no graspable feature) is a result of the
        # benchmark, not a reason to stop it.
        refused = str(error)
    forced = {"planned": None, "proximal": "proximal", "distal": "distal"}
    result: Plan | None
    for task in config.tasks:
        for variant, trajectory in forced.items():
            if prepared is None:
                reason, result = refused, None
            else:
                try:
                    planned = plan(
                        prepared,
                        task=task,
                        hand=hand,
                        wrist_error=config.wrist_error,
                        options=PlanOptions(trajectory=trajectory),
                    )
                except OutOfReachError as error:
                    record["skipped"] = str(error)
                    record["results"] = []
                    return record
                except PlanningError as error:
                    reason, result = str(error), None
                else:
                    timings["planning"] += planned.timings["planning"]
                    reason, result = planned.reason, planned
            if result is None or not result.grasps:
                names = [variant] + (["no-expansion"] if variant == "planned" else [])
                for name in names:
                    record["results"].append(
                        {
                            "task": task,
                            "variant": name,
                            "strategy": "",
                            "reason": reason,
                            "min_friction": None,
                            "trials": [],
                        }
                    )
                continue
            _, grasp = grasp_from_plan(result)
            mu = result.grasps[0].quality.min_friction
            execute(task, variant, grasp, mu)
            if variant == "planned":
                # The same grasp executed from its fitted preshape, not opened for the error.
                _, unexpanded = grasp_from_plan(result, start="preshape")
                execute(task, "no-expansion", unexpanded, mu)
    cloud = fuse(scans, min_height=TABLE_HEIGHT)
    execute("-", "naive", naive_grasp(hand, cloud.points), None)
    record["trial_seconds"] = seconds
    return record


def read_results(path: Path) -> list[dict[str, Any]]:
    """The complete records of a results file; a last line cut short by an interruption (or
    any line that is not an object's record) ends them (those objects run again)."""
    if not path.is_file():
        return []
    records = []
    # Line by line: a long run's results may be larger than one document is allowed to be.
    with path.open("rb") as lines:
        for line in lines:
            try:
                record = parse_json(line.decode("utf-8"), error=SimError, where=str(path))
            except (SimError, UnicodeDecodeError):
                break
            if not (isinstance(record, dict) and isinstance(record.get("object"), str)):
                break
            records.append(record)
    return records


def run_benchmark(
    objects: Sequence[BenchObject],
    config: BenchConfig,
    out: str | Path,
    *,
    jobs: int = 1,
    limit: int | None = None,
    progress: Callable[[int, int, str], None] | None = None,
) -> list[dict[str, Any]]:
    """Run every object not yet in ``out``/results.jsonl, appending its record as it finishes.

    ``jobs`` processes run objects in parallel; ``limit`` stops after that many new objects
    (an interruption on purpose); ``progress(done, total, name)`` is called after each.
    A results file written with another configuration is refused. Returns all records, in the
    order of ``objects``."""
    if jobs < 1:
        raise SimError(f"--jobs: expected at least 1 process, got {jobs}")
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / RESULTS
    config_path = folder / "config.json"
    wanted = asdict(config)
    if config_path.is_file() and path.is_file():
        found = read_json(config_path, error=SimError, what="benchmark configuration")
        if found != json.loads(json.dumps(wanted)):
            raise SimError(
                f"{str(folder)!r} holds results of another configuration ({found}); "
                "accepted: the same options, or a new --out folder"
            )
    config_path.write_text(json.dumps(wanted, indent=1), encoding="utf-8")
    done = {r["object"]: r for r in read_results(path)}
    # Rewrite without a cut-short last line, so that appends start on a fresh line.
    path.write_text("".join(json.dumps(r) + "\n" for r in done.values()), encoding="utf-8")
    todo = [o for o in objects if o.name not in done]
    if limit is not None:
        todo = todo[:limit]
    total, count = len(objects), len(done)

    def finished(record: dict[str, Any]) -> None:
        nonlocal count
        with path.open("a", encoding="utf-8") as f:
            f.write(json.dumps(record) + "\n")
        done[record["object"]] = record
        count += 1
        if progress:
            progress(count, total, record["object"])

    if jobs == 1:
        for obj in todo:
            finished(run_object(obj, config))
    else:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = [pool.submit(run_object, obj, config) for obj in todo]
            for future in as_completed(futures):
                finished(future.result())
    return [done[o.name] for o in objects if o.name in done]
