"""Cylinder fit benchmark: accuracy against the Cramer-Rao floor, real scans, and speed.

Three parts (``--parts``, default all):

``accuracy``
    Clouds like the paper's: the virtual profiler on the arm scans the Table 1 bushing (15
    effective profiles of 636 rays, ~120 deg of arc, ~9300 points). The boom is coarse-positioned
    0.5 deg off parallel (``--misalignment``): with a perfectly parallel boom every profile plane is
    exactly perpendicular to the axis and a method that takes the normal of three points of one
    profile (pyransac3d) returns the boom direction, i.e. the truth, by accident. Cases: range noise
    0.2 mm and 1 mm, with and without 3 % spurious returns 5-100 mm off along their ray, and range
    noise growing with incidence as ``sigma / |cos i|^k`` (k = 1, :mod:`bushing_pin.scan.noise`).
    Ours gets ``--clouds`` Monte Carlo clouds per case, each peer ``--peer-clouds``; printed: RMS
    axis angle error, RMS axis position error at the centroid, RMS radius error, each with its ratio
    to the Cramer-Rao floor of that noise (clean points).
``real``
    The two real scans of tests/data (NOTICE): a mug (PCL stereo tutorial scene, 15608 points, its
    inner wall seen through the opening) and a can (Object Segmentation Database, Kinect, 10249
    points). No ground truth: each method's radius and axis are compared with the independent
    SciPy fit of the tests (:mod:`tests.scan.reference_fit`, the same estimator written again).
``speed``
    :func:`benchmarks._timing.interleaved` runs (``--runs``) of every method on one cloud each (the
    paper cloud at 1 mm, the mug, the can): median time per fit and, for each, the speed-up relative
    to pyransac3d with its range over the runs.

Peers, each in its best documented configuration: pyransac3d ``Cylinder.fit`` with its default
``maxIteration=10000`` and ``thresh`` three times the noise (the synthetic sigma; for a real cloud
the robust sigma of the independent fit's residuals); its docstring warns that the cylinder RANSAC
"does NOT present good results on real data". scikit-spatial ``Cylinder.best_fit`` (least squares,
no outlier rejection). cylinder-fitting ``fit`` (Eberly's method, pure-Python loops: a 1/10
subsample, loaded from its ``fitting.py`` because its ``__init__`` forces the TkAgg backend).

Run from the repo root (the ``bench-scan`` extra installs the peers):
    .venv/bin/python -m benchmarks.bench_cylinder [--clouds 200] [--peer-clouds 1] [--runs 5]
        [--parts accuracy,real,speed]
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import random
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from benchmarks._results import add_write_option, published
from benchmarks._timing import Case, interleaved, table
from bushing_pin import Manipulator
from bushing_pin.scan import ProfilerSettings, SweepSettings, add_outliers, cylinder_crlb, fit_cylinder, scan_bushing
from bushing_pin.scan.noise import range_sigma_factor
from bushing_pin.scan.pcd import read_pcd_file
from bushing_pin.scene import Bushing, axis_angle_deg

Fit = tuple[np.ndarray, np.ndarray, float]  # point on axis, direction, radius
FitFn = Callable[[np.ndarray, np.ndarray], Fit]
DATA = Path(__file__).resolve().parents[1] / "tests" / "data"
RANSAC_ITERATIONS = 10_000  # pyransac3d's default


@dataclass
class Method:
    name: str
    fit: FitFn
    clouds: int


def _ours(rays: bool, k: float = 0.0) -> FitFn:
    def run(points: np.ndarray, dirs: np.ndarray) -> Fit:
        f = fit_cylinder(points, directions=dirs if rays else None, incidence_exponent=k)
        return f.point, f.direction, f.radius

    return run


def _ransac(thresh: float, iterations: int) -> FitFn | None:
    try:
        import pyransac3d
    except ImportError:
        return None

    def run(points: np.ndarray, _dirs: np.ndarray) -> Fit:
        r = pyransac3d.Cylinder().fit(points, thresh=thresh, maxIteration=iterations)
        return np.asarray(r.center, float), np.asarray(r.axis, float), float(r.radius)

    return run


def _skspatial() -> FitFn | None:
    try:
        from skspatial.objects import Cylinder
    except ImportError:
        return None

    def run(points: np.ndarray, _dirs: np.ndarray) -> Fit:
        c = Cylinder.best_fit(points)
        return np.asarray(c.point, float), np.asarray(c.vector, float), float(c.radius)

    return run


def _cylinder_fitting() -> FitFn | None:
    spec = importlib.util.find_spec("cylinder_fitting")
    if spec is None or not spec.submodule_search_locations:
        return None
    path = os.path.join(spec.submodule_search_locations[0], "fitting.py")
    mspec = importlib.util.spec_from_file_location("_cylinder_fitting_fitting", path)
    module = importlib.util.module_from_spec(mspec)
    mspec.loader.exec_module(module)

    def run(points: np.ndarray, _dirs: np.ndarray) -> Fit:
        w, c, r, _ = module.fit(points[::10])
        return np.asarray(c, float), np.asarray(w, float), float(r)

    return run


def _errors(fit: Fit, centroid: np.ndarray, truth: Bushing) -> tuple[float, float, float]:
    p, d, r = fit
    d = d / np.linalg.norm(d)
    foot = p + ((centroid - p) @ d) * d
    return (
        float(np.radians(axis_angle_deg(d, truth.direction))),
        float(truth.distance_to_axis(foot[None])[0]),
        float(r - truth.radius),
    )


def _paper_geometry(misalignment_deg: float):
    arm = Manipulator.from_urdf()
    truth = Bushing()
    scan = scan_bushing(arm, truth, ProfilerSettings.paper(), SweepSettings(misalignment=np.radians(misalignment_deg)))
    T, U = scan.true_points, scan.directions
    y = T - truth.point
    n = y - np.outer(y @ truth.direction, truth.direction)
    cos = np.abs(np.einsum("ij,ij->i", n / np.linalg.norm(n, axis=1)[:, None], U))
    return scan, truth, T, U, cos


def _noisy(T, U, cos, sigma, k, outliers, rng):
    pts = T + (sigma * range_sigma_factor(cos, k) * rng.standard_normal(len(T)))[:, None] * U
    mask = np.zeros(len(T), dtype=bool)
    if outliers:
        pts, mask = add_outliers(pts, U, outliers, rng)
    return pts, mask


def accuracy(args) -> None:
    scan, truth, T, U, cos = _paper_geometry(args.misalignment)
    print(
        f"Accuracy: {scan.n_profiles} profiles, {scan.n_effective} effective, {len(T)} points, boom "
        f"{args.misalignment} deg off parallel; {args.clouds} clouds for ours, {args.peer_clouds} per peer:\n"
    )
    cases = [(0.0002, 0.0, 0.0), (0.0002, 0.03, 0.0), (0.001, 0.0, 0.0), (0.001, 0.03, 0.0)]
    cases += [(0.001, 0.0, 1.0), (0.001, 0.03, 1.0)]
    rows, bar = [], tqdm(disable=args.no_progress, desc="fits", unit="fit")
    for sigma, outl, k in cases:
        methods = [Method(f"**ours, ray-aware{f' (k = {k:g})' if k else ''}**", _ours(True, k), args.clouds)]
        if k:
            methods.append(Method("ours, ray-aware, weighted as if k = 0", _ours(True), args.clouds))
        methods.append(Method("ours, points only", _ours(False), args.clouds))
        for name, fn in (
            (
                f"pyransac3d ({args.ransac_iterations} it., thresh {3 * sigma * 1e3:g} mm)",
                _ransac(3 * sigma, args.ransac_iterations),
            ),
            ("scikit-spatial", _skspatial()),
            ("cylinder-fitting (1/10)", _cylinder_fitting()),
        ):
            if fn is not None and args.peer_clouds > 0:
                methods.append(Method(name, fn, args.peer_clouds))
        rng = np.random.default_rng([args.seed, int(sigma * 1e6), int(outl * 100), int(k * 10)])
        random.seed(args.seed)  # pyransac3d samples with the global random module
        clouds = [_noisy(T, U, cos, sigma, k, outl, rng) for _ in range(max(m.clouds for m in methods))]
        clean = ~clouds[0][1]
        floor = cylinder_crlb(
            T[clean], truth.point, truth.direction, truth.radius, sigma, U[clean], incidence_exponent=k
        )
        fl = np.array([floor.angle, floor.position, floor.radius])
        rows.append((sigma, outl, k, "floor", fl, np.ones(3), None, 0))
        for m in methods:
            errs, times, failures = [], [], 0
            for pts, _ in clouds[: m.clouds]:
                t0 = time.perf_counter()
                try:
                    fit = m.fit(pts, U)
                except Exception:  # a peer that fails counts as a failure, not a crash
                    failures += 1
                    bar.update()
                    continue
                times.append(time.perf_counter() - t0)
                errs.append(_errors(fit, pts.mean(axis=0), truth))
                bar.update()
            rms = np.sqrt(np.mean(np.square(errs), axis=0)) if errs else np.full(3, np.nan)
            name = m.name + (f", {failures} of {m.clouds} failed" if failures else "")
            rows.append((sigma, outl, k, name, rms, rms / fl, float(np.median(times)) if times else None, len(errs)))
    bar.close()
    cols = ["noise", "outliers", "method", "clouds", "angle (deg)", "x floor", "position (mm)", "x floor"]
    print("| " + " | ".join([*cols, "radius (mm)", "x floor", "time/fit"]) + " |")
    print("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    last = None
    for sigma, outl, k, name, rms, ratio, t, n in rows:
        head = (sigma, outl, k) != last
        last = (sigma, outl, k)
        noise = f"{sigma * 1e3:g} mm" + (f" / cos^{k:g}" if k else "") if head else ""
        cells = (
            f"{np.degrees(rms[0]):.5f} | {ratio[0]:.3g} | {rms[1] * 1e3:.4f} | {ratio[1]:.3g} | "
            f"{rms[2] * 1e3:.4f} | {ratio[2]:.3g}"
        )
        when = "-" if t is None else f"{t * 1e3:.1f} ms (1 run)"
        print(f"| {noise} | {f'{outl * 100:g} %' if head else ''} | {name} | {n or '-'} | {cells} | {when} |")
    ours = [r for r in rows if r[3].startswith("**ours")]
    print(
        f"\nours (ray-aware, the sensor's k): worst ratio to the floor {max(float(np.max(r[5])) for r in ours):.3f}; "
        f"Monte Carlo: an RMS over n clouds has a relative standard error of about 1/sqrt(2 n) "
        f"({100 / np.sqrt(2 * args.clouds):.1f} % at n = {args.clouds}); the time column is one run's median "
        "(the speed part interleaves)"
    )


def _real_clouds():
    from tests.scan.reference_fit import reference_fit
    from tests.scan.test_real_clouds import CLOUDS

    out = []
    for name, rough_axis in CLOUDS:
        pc = read_pcd_file(DATA / name)
        P, U = pc.cloud.points, pc.rays_from_viewpoint()
        ref_points = reference_fit(P, rough_axis)
        ref_rays = reference_fit(P, rough_axis, U)
        y = P - ref_points[0]
        res = np.linalg.norm(y - np.outer(y @ ref_points[1], ref_points[1]), axis=1) - ref_points[2]
        robust_sigma = 1.4826 * float(np.median(np.abs(res - np.median(res))))
        out.append((name, P, U, rough_axis, ref_points, ref_rays, robust_sigma, reference_fit))
    return out


def _real_methods(P, U, rough_axis, robust_sigma, reference_fit, iterations) -> list[tuple[str, Callable[[], Fit]]]:
    def ref(rays: bool) -> Callable[[], Fit]:
        def run() -> Fit:
            p, d, R, *_ = reference_fit(P, rough_axis, U if rays else None)
            return p, d, R

        return run

    methods = [
        ("ours, points only", lambda: _ours(False)(P, U)),
        ("ours, rays from the viewpoint", lambda: _ours(True)(P, U)),
        ("ours, rays, k = 1", lambda: _ours(True, 1.0)(P, U)),
        ("independent fit (SciPy least_squares), points", ref(False)),
        ("independent fit, rays", ref(True)),
    ]
    ransac = _ransac(3 * robust_sigma, iterations)
    if ransac is not None:
        label = f"pyransac3d ({iterations} it., thresh {3 * robust_sigma * 1e3:.1f} mm)"
        methods.append((label, lambda: ransac(P, U)))
    return methods


def real(args) -> None:
    args.results.section("real")
    print("Real scans (tests/data, NOTICE): radius and axis against the independent fit of the same mode:\n")
    cols = ["cloud", "method", "radius (mm)", "vs independent", "axis vs independent (deg)", "median abs residual (mm)"]
    print("| " + " | ".join([*cols, "time/fit (1 run)"]) + " |")
    print("|---|---|---:|---:|---:|---:|---:|")
    extra = [("scikit-spatial (no outlier rejection)", _skspatial())]
    for name, P, U, rough_axis, ref_points, ref_rays, robust_sigma, reference_fit in _real_clouds():
        random.seed(args.seed)
        methods = _real_methods(P, U, rough_axis, robust_sigma, reference_fit, args.ransac_iterations)
        methods += [(n, (lambda fn=fn, P=P, U=U: fn(P, U))) for n, fn in extra if fn is not None]
        for label, fn in methods:
            t0 = time.perf_counter()
            try:
                p, d, R = fn()
            except Exception as exc:  # report, do not crash
                print(f"| {name} | {label} | failed: {type(exc).__name__} | | | | |")
                continue
            dt = time.perf_counter() - t0
            d = d / np.linalg.norm(d)
            ref = ref_rays if ("rays" in label and "independent" not in label) else ref_points
            y = P - p
            mad = np.median(np.abs(np.linalg.norm(y - np.outer(y @ d, d), axis=1) - R))
            print(
                f"| {name} ({len(P)} pts) | {label} | {R * 1e3:.3f} | {100 * (R / ref[2] - 1):+.2f} % | "
                f"{axis_angle_deg(d, ref[1]):.3f} | {mad * 1e3:.2f} | {dt * 1e3:.0f} ms |"
            )
    print(
        "\n(rays: from the PCD VIEWPOINT, the camera at the origin. 'vs independent': our ray-aware fits against the"
        " independent ray-aware fit, every other row (the independent ray-aware fit itself included) against the"
        " independent points fit. Median absolute radial residual over all points, handle and inner wall included.)"
    )


def speed(args) -> None:
    args.results.section("speed")
    print(f"Speed, {args.runs} interleaved runs; load average {os.getloadavg()[0]:.1f} at the start.\n")
    _, _, T, U, cos = _paper_geometry(args.misalignment)
    rng = np.random.default_rng(args.seed)
    pts, _ = _noisy(T, U, cos, 0.001, 0.0, 0.0, rng)
    clouds = [(f"paper cloud, 1 mm ({len(pts)} points)", pts, U, None)]
    clouds += [(f"{n} ({len(P)} points)", P, V, (ax, sig, ref)) for n, P, V, ax, _, _, sig, ref in _real_clouds()]
    for label, P, V, real_info in clouds:
        if real_info is None:
            fns = [
                ("ours, points only", lambda P=P, V=V: _ours(False)(P, V)),
                ("ours, ray-aware", lambda P=P, V=V: _ours(True)(P, V)),
            ]
            ransac = _ransac(0.003, args.ransac_iterations)
            if ransac is not None:
                fns.append((f"pyransac3d ({args.ransac_iterations} it.)", lambda P=P, V=V, f=ransac: f(P, V)))
        else:
            fns = _real_methods(P, V, *real_info, args.ransac_iterations)
        cases = [Case(n, fn, 1) for n, fn in fns]
        random.seed(args.seed)
        timings = interleaved(cases, runs=args.runs)
        reference = next((t for t in timings if t.name.startswith("pyransac3d")), timings[0])
        print(f"{label}:\n")
        print(table(timings, reference, unit="fits"))
        print()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--clouds", type=int, default=200, help="Monte Carlo clouds per case for our fit (default 200)")
    ap.add_argument("--peer-clouds", type=int, default=1, help="clouds per case for each peer (default 1; 0: none)")
    ap.add_argument("--runs", type=int, default=5, help="interleaved runs of the speed part (default 5)")
    ap.add_argument(
        "--ransac-iterations",
        type=int,
        default=RANSAC_ITERATIONS,
        help=f"pyransac3d maxIteration (default {RANSAC_ITERATIONS}, its own default)",
    )
    ap.add_argument("--parts", default="accuracy,real,speed", help="comma-separated: accuracy, real, speed")
    ap.add_argument("--misalignment", type=float, default=0.5, help="boom yaw error during the scan (deg)")
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_write_option(ap)
    args = ap.parse_args()
    parts = {p.strip() for p in args.parts.split(",")}
    unknown = parts - {"accuracy", "real", "speed"}
    if unknown:
        ap.error(f"unknown parts {sorted(unknown)}; choose from accuracy, real, speed")
    _, _, T, U, _ = _paper_geometry(args.misalignment)
    fit_cylinder(T, directions=U)  # warm-up (imports, caches)
    said = {
        "accuracy": f"accuracy: {args.clouds} clouds for ours, {args.peer_clouds} per peer",
        "real": "real scans: 1 run of each fit",
        "speed": f"speed: {args.runs} interleaved runs",
    }
    runs = "; ".join(text for part, text in said.items() if part in parts)
    with published("bench_cylinder", write=args.write, runs=runs, peers=PEERS) as res:
        args.results = res
        if "accuracy" in parts:
            accuracy(args)
        if "real" in parts:
            real(args)
        if "speed" in parts:
            speed(args)


#: The peers' distributions (the ``bench-scan`` extra), named with their versions in the header.
PEERS = ("pyransac3d", "scikit-spatial", "cylinder-fitting")


if __name__ == "__main__":
    main()
