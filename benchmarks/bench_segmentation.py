"""Segmentation benchmark over the procedural object set, and timing against grid size.

Scans every procedural object with the simulated striper (two views, 256 levels, noise of one
level), segments it, and compares each view's labels with the ground truth (Hoover et al.,
T = 0.8). Prints: the share of true surfaces seen over at least 200 mm² in a view that are
correctly detected, the under-segmentation count, the mean angle error between adjacent
correctly detected planes, the worst relative radius error of detected spheres and cylinders,
the median time of one 100 x 100 view, of the paper's two-view cuboid scene (and of its
features stage) and how the time grows up to 640 x 480.

With ``--seeds S [S ...]`` the accuracy part is repeated for each noise seed set ``S``
(object ``k`` is scanned with noise seed ``1000 * S + k``; set 0 is the default) and a line
per set and the worst set are printed.

Run: python3 benchmarks/bench_segmentation.py [--seeds 0 1 2 3 4] [--no-timing]
"""

from __future__ import annotations

import argparse

import numpy as np

from preshape.segmentation import segment
from preshape.segmentation.hoover import hoover_compare
from preshape.sensing.objects import ProceduralObject, procedural_set, sphere
from preshape.sensing.scan import RangeScan, ScanSet
from preshape.sensing.scenes import scan_scene
from preshape.sensing.striper import scan_object
from timing import median_seconds, median_wall_and_cpu, report

MIN_AREA = 200e-6  # m²
# Surfaces whose normal is further than about 75 degrees from the ray are reported apart.
GRAZING_COS = 0.25
LEVELS = 256
NOISE = 1.0


def seen_areas(obj: ProceduralObject, view: RangeScan) -> dict[int, tuple[float, float]]:
    """Per true surface that ``view`` sees: its seen area (m²), from the true normals, and the
    median cosine between its normals and the direction to the sensor."""
    assert view.labels is not None
    points = view.points_world()
    toward = -view.T_world_sensor[:3, 2]
    out = {}
    for s in obj.surfaces:
        mask = view.labels == s.id
        if not mask.any():
            continue
        cos = np.abs(s.normals(points[mask]) @ toward)
        area = float(np.sum(view.pixel_size**2 / np.maximum(cos, 0.01)))
        out[s.id] = (area, float(np.median(cos)))
    return out


def accuracy(seed_set: int = 0, *, verbose: bool = True) -> tuple[int, int, int]:
    """Scan and segment the procedural set with noise seeds ``1000 * seed_set + k``; print
    the figures and return (detected, seen, under-segmentations)."""
    seen = detected = under = 0
    grazing = grazing_detected = 0
    angles: list[float] = []
    radius_errors: list[float] = []
    for k, obj in enumerate(procedural_set()):
        scans = scan_object(obj, levels=LEVELS, noise=NOISE, seed=1000 * seed_set + k)
        seg = segment(scans)
        truth_normals = {s.id: s.params["normal"] for s in obj.surfaces if s.kind == "plane"}
        seg_normals = {p.id: p.params["normal"] for p in seg.patches if p.kind == "plane"}
        by_id = {p.id: p for p in seg.patches}
        line = []
        for view, labels in zip(scans.views, seg.labels, strict=True):
            assert view.labels is not None
            result = hoover_compare(
                view.labels, labels, truth_normals=truth_normals, seg_normals=seg_normals
            )
            match = dict(result.correct)
            areas = seen_areas(obj, view)
            big = [i for i, (a, _) in areas.items() if a >= MIN_AREA]
            seen += len(big)
            detected += sum(i in match for i in big)
            edge_on = [i for i in big if areas[i][1] < GRAZING_COS]
            grazing += len(edge_on)
            grazing_detected += sum(i in match for i in edge_on)
            under += len(result.under)
            angles.extend(result.angle_errors)
            for t, m in result.correct:
                truth = obj.surfaces[t]
                if truth.kind != "plane":
                    found = by_id[m]
                    r_true = float(np.asarray(truth.params["radius"]))
                    r = float(np.asarray(found.params.get("radius", np.nan)))
                    err = abs(r - r_true) / r_true if found.kind == truth.kind else np.inf
                    radius_errors.append(err)
            c = result.counts()
            line.append(
                f"v{view.view_id}: {sum(i in match for i in big)}/{len(big)} big, "
                f"{c['correct']} correct {c['over']} over {c['under']} under "
                f"{c['missed']} missed {c['noise']} noise"
            )
        if verbose:
            print(f"{obj.name:32s} {len(seg.features)} features  " + "; ".join(line))
    print(f"noise seed set {seed_set}:")
    print(
        f"true surfaces seen >= 200 mm² correctly detected (T=0.8): {detected}/{seen} "
        f"= {100.0 * detected / seen:.1f}%"
    )
    rest, found = seen - grazing, detected - grazing_detected
    print(
        f"  of which seen within {np.degrees(np.arccos(GRAZING_COS)):.0f} deg of the ray: "
        f"{found}/{rest} = {100.0 * found / rest:.1f}%; "
        f"nearer edge-on: {grazing_detected}/{grazing}"
    )
    print(f"under-segmentations: {under}")
    print(
        f"mean angle error between adjacent correctly detected planes: "
        f"{np.degrees(np.mean(angles)):.3f} deg over {len(angles)} pairs"
    )
    print(
        f"sphere/cylinder radius error: worst {100.0 * max(radius_errors):.2f}%, "
        f"mean {100.0 * np.mean(radius_errors):.2f}% over {len(radius_errors)} detections"
    )
    return detected, seen, under


def fitted_view(obj: ProceduralObject, shape: tuple[int, int], pixel: float) -> RangeScan:
    """The first view of ``obj`` at ``pixel`` spacing, cropped or padded to ``shape``."""
    view = scan_object(obj, levels=LEVELS, noise=NOISE, seed=0, pixel=pixel).views[0]
    depth = np.full(shape, np.nan)
    h, w = min(shape[0], view.shape[0]), min(shape[1], view.shape[1])
    r0, c0 = (view.shape[0] - h) // 2, (view.shape[1] - w) // 2
    depth[:h, :w] = view.depth[r0 : r0 + h, c0 : c0 + w]
    origin = view.origin + pixel * np.array([c0, r0])
    return RangeScan(
        depth=depth,
        T_world_sensor=view.T_world_sensor,
        pixel_size=pixel,
        depth_step=view.depth_step,
        origin=origin,
    )


def timing() -> None:
    worst = worst_cpu = 0.0
    for obj in procedural_set():
        view = fitted_view(obj, (100, 100), 1e-3)
        seconds, cpu = median_wall_and_cpu(
            lambda v=view: segment(ScanSet(views=(v,))), repeat=20, warmup=2
        )
        report(f"segment one 100x100 view: {obj.name}", seconds)
        print(f"    CPU median {cpu * 1e3:.3f} ms")
        worst, worst_cpu = max(worst, seconds), max(worst_cpu, cpu)
    report("segment one 100x100 view: slowest object", worst)
    print(f"    slowest CPU median {worst_cpu * 1e3:.3f} ms")
    scans = scan_scene("cuboid")
    wall, cpu = median_wall_and_cpu(lambda: segment(scans), repeat=20, warmup=2)
    report("segment the cuboid scene (two views)", wall)
    print(f"    CPU median {cpu * 1e3:.3f} ms")
    stage = [segment(scans).timings["features"] for _ in range(20)]
    report("    of which the features stage", float(np.median(stage)))
    obj = sphere(0.03)
    for shape, pixel in (((100, 100), 0.8e-3), ((240, 320), 0.3e-3), ((480, 640), 0.15e-3)):
        view = fitted_view(obj, shape, pixel)
        t = median_seconds(lambda v=view: segment(ScanSet(views=(v,))), repeat=5, warmup=1)
        n = shape[0] * shape[1]
        report(f"segment one {shape[1]}x{shape[0]} view ({pixel * 1e3:.2f} mm pixels)", t)
        print(
            f"    {t / n * 1e9:.0f} ns per pixel, {int(np.isfinite(view.depth).sum())} valid pixels"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0], help="noise seed sets")
    parser.add_argument("--no-timing", action="store_true", help="skip the timing part")
    args = parser.parse_args()
    results = [accuracy(s, verbose=len(args.seeds) == 1) for s in args.seeds]
    if len(results) > 1:
        print("per noise seed set: correctly detected, under-segmentations")
        for s, (found, seen, under) in zip(args.seeds, results, strict=True):
            print(f"  set {s}: {found}/{seen} = {100.0 * found / seen:.1f}%, {under} under")
        worst = min(100.0 * found / seen for found, _, _ in results)
        total_found = sum(r[0] for r in results)
        total_seen = sum(r[1] for r in results)
        print(
            f"worst set {worst:.1f}%, all sets {total_found}/{total_seen} = "
            f"{100.0 * total_found / total_seen:.1f}%, under-segmentations "
            f"{sum(r[2] for r in results)}"
        )
    if not args.no_timing:
        timing()


if __name__ == "__main__":
    main()
