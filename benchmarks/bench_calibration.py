"""Calibration benchmark: bushing-pin vs FIGAROH, each in its best documented configuration.

Run from the repo root: ``.venv/bin/python -m benchmarks.bench_calibration [--seeds 20] [--runs 5]``
(FIGAROH from the ``bench-calibration`` extra).

1. **Synthetic campaigns of this robot** (issue 4 item 7): 50 training poses, 0.05 mm noise per axis,
   tool position measured (laser tracker), unknown base and tool frames; joint errors 1 mm / 2 mrad,
   frames 5 mm / 5 mrad; 200 held-out poses, noise-free truth. FIGAROH 1.0 (``BaseCalibration``,
   ``calibration_level: full_params``, unknown base and tip frames) gets the committed URDF and the same
   CSV data. Its estimation guide recommends, when the typical error sizes are known, ``estimation:
   {method: map}`` or ``{method: excitation}`` with those sizes as ``priors`` and the noise estimated
   from the data (``noise_std: null``): that is what runs here, with the true sizes. Its default
   (``structural``) is a footnote. Accuracy is the median over the seeds.
2. **Time** of one fit and end to end, as ratios with their spread over ``--runs`` interleaved runs
   (one seed): *fit* = our :func:`identify` vs FIGAROH's ``initialize()`` + ``solve()`` (each includes
   its own parameter selection); *end to end* = from the CSV file to the held-out predictions (ours:
   read the CSV, identify, predict; FIGAROH: construct from its YAML and CSV, initialize, solve,
   ``calc_updated_fkm``).
3. **The TIAGo motion-capture campaign** (real data, tests/data/tiago): 5-fold cross-validation over the
   postures, the same folds for everyone, marker 1 as in FIGAROH's example (its base and tip guesses,
   1 mm noise). Nothing beyond the URDF is known about this robot's errors, for which FIGAROH's guide
   recommends ``map_cv`` or ``cv_subset``; ``excitation`` and ``map`` (default priors) and
   ``structural`` are shown too. Ours: every candidate of ``calibrate fit --cv``, and the whole
   selection (``--cv 4`` inside each training fold, nested) as a user would run it.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import logging
import os
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from benchmarks._results import Results, add_write_option, published
from benchmarks._timing import Timing, fmt_ratio, fmt_time, speedup
from bushing_pin import Manipulator
from bushing_pin.calibration import Chain, FitOptions, Marker, Noise, identify, measure, true_robot, validate
from bushing_pin.calibration.files.csvio import read_measured_campaign, write_campaign
from bushing_pin.calibration.identification.poses import candidate_set, expected_rms, poses_needed, select_poses
from bushing_pin.calibration.identification.selection import DEFAULT_CANDIDATES, MAP_CANDIDATE, folds_of, select_model
from bushing_pin.calibration.identification.validate import held_out_errors, observation_jacobian
from bushing_pin.description import default_urdf_path
from bushing_pin.example_robots import robots_dir
from bushing_pin.urdf_read import load_pin_model

NOISE = Noise(sigma=5e-5, sigma_rot=1e-4)
EXACT = Noise(sigma=1e-300, sigma_rot=1e-300)
TRUE_PRIORS = {"translation": 1e-3, "rotation": 2e-3, "joint_offset": 2e-3, "prismatic_offset": 1e-3}
TIAGO_CSV = Path(__file__).resolve().parents[1] / "tests" / "data" / "tiago" / "qualisys_base_hand_calibration.csv"
TIAGO_JOINTS = ["torso_lift_joint"] + [f"arm_{k}_joint" for k in range(1, 8)]


def _problem(arm, chain, seed, kind="position", outliers=0.0):
    robot = true_robot(chain, seed=seed)
    train = measure(
        chain, robot, arm.random_configuration(1000 + seed, 50), kind, NOISE, seed, outlier_fraction=outliers
    )
    ref_kind = "distance" if kind == "distance" else "position"
    held = measure(chain, robot, arm.random_configuration(5000 + seed, 200), ref_kind, EXACT, seed)
    return train, held


def ours(arm, chain, seeds, kind="position", outliers=0.0, loss="linear"):
    """Rows ``(held-out RMS, floor, parameters, seconds)`` of our fits (m, s)."""
    rows = []
    for seed in seeds:
        train, held = _problem(arm, chain, seed, kind, outliers)
        t0 = time.perf_counter()
        result = identify(chain, train, NOISE, FitOptions(loss=loss))
        seconds = time.perf_counter() - t0
        v = validate(chain, result, train, held)
        rows.append((v.rms_calibrated, v.cramer_rao_rms, result.base_indices.size, seconds))
    return np.array(rows)


# ---------------------------------------------------------------- FIGAROH
class _Figaroh:
    """FIGAROH 1.0 driven like its examples: a YAML task, a CSV of ``x1,y1,z1`` and joint columns."""

    def __init__(self) -> None:
        import pinocchio as pin
        from figaroh.calibration import BaseCalibration
        from figaroh.calibration.calibration_tools import calc_updated_fkm

        class Calibration(BaseCalibration):
            def cost_function(self, var):
                return self.PEE_measured - calc_updated_fkm(
                    self.model, self.data, var, self.q_measured, self.calib_config
                )

        logging.disable(logging.CRITICAL)
        warnings.filterwarnings("ignore")
        self.pin, self.cls, self.fkm = pin, Calibration, calc_updated_fkm
        self.tmp = tempfile.TemporaryDirectory()

    def robot(self, urdf: Path):
        return self.pin.RobotWrapper(self.pin.buildModelFromUrdf(str(urdf)))  # kinematics only, no meshes

    def config(self, csv: str, n: int, method: str, tool: str, priors=None, poses=None, joints=None) -> str:
        import yaml

        params = {"calibration_level": "full_params"}
        if method != "structural":
            params["estimation"] = {"method": method, **({"priors": priors} if priors else {})}
        marker = {"measurable_dof": [True, True, True, False, False, False]}
        if joints:
            marker["reference_joint"] = joints[-1]
        cfg = {
            "robot": {"name": "bench", **({"properties": {"joints": {"active_joints": joints}}} if joints else {})},
            "tasks": {
                "calibration": {
                    "type": "calibration",
                    "kinematics": {"base_frame": "universe", "tool_frame": tool},
                    "measurements": {"markers": [marker], "poses": poses or {}},
                    "parameters": params,
                    "data": {"source_file": csv, "number_of_samples": n},
                }
            },
        }
        path = os.path.join(self.tmp.name, f"cfg_{method}.yaml")
        with open(path, "w", encoding="utf-8") as fh:
            yaml.safe_dump(cfg, fh)
        return path

    def construct(self, robot, cfg: str):
        with contextlib.redirect_stdout(io.StringIO()):
            cal = self.cls(robot, cfg)
        # not filled from the YAML by figaroh 1.0.2 (KeyError 'known_baseframe' otherwise)
        cal.calib_config["known_baseframe"] = False
        cal.calib_config["known_tipframe"] = False
        return cal

    def fit(self, cal) -> float:
        """``initialize()`` + ``solve()``; returns the seconds."""
        with contextlib.redirect_stdout(io.StringIO()):
            t0 = time.perf_counter()
            cal.initialize()
            cal.solve(enable_logging=False)
            return time.perf_counter() - t0

    def predict(self, cal, Q: np.ndarray) -> np.ndarray:
        cfg = dict(cal.calib_config, NbSample=len(Q))
        return np.asarray(self.fkm(cal.model, cal.data, cal.var_, Q, cfg)).reshape(3, -1).T


def _write_bushing_csv(path: str, arm, camp) -> None:
    import pandas as pd

    df = pd.DataFrame(camp.Q, columns=arm.joint_names)
    df["x1"], df["y1"], df["z1"] = camp.points.T
    df.to_csv(path, index=False)


def figaroh_synthetic(fig: _Figaroh, arm, chain, seeds, method: str) -> np.ndarray:
    """Rows ``(held-out RMS, parameters, seconds)`` of FIGAROH on our synthetic problems."""
    robot = fig.robot(default_urdf_path())
    rows = []
    for seed in seeds:
        train, held = _problem(arm, chain, seed)
        csv = os.path.join(fig.tmp.name, "train.csv")
        _write_bushing_csv(csv, arm, train)
        cal = fig.construct(robot, fig.config(csv, 50, method, "hook_tcp", TRUE_PRIORS))
        seconds = fig.fit(cal)
        err = np.linalg.norm(fig.predict(cal, held.Q) - held.points, axis=1)
        rows.append((float(np.sqrt(np.mean(err**2))), len(cal.calib_config["param_name"]), seconds))
    return np.array(rows)


def timings(fig: _Figaroh | None, arm, chain, runs: int) -> list[tuple[str, Timing, Timing]]:
    """Interleaved timings of one fit and end to end: ``[(label, ours, peer)]``."""
    train, held = _problem(arm, chain, 0)
    tmp = tempfile.mkdtemp()
    ours_csv = os.path.join(tmp, "campaign.csv")
    write_campaign(ours_csv, train, arm.model)
    samples = {k: [] for k in ("ours_fit", "ours_e2e", "fig_fit", "fig_e2e")}
    robot = fig.robot(default_urdf_path()) if fig else None
    fig_csv = os.path.join(tmp, "figaroh.csv")
    if fig:
        _write_bushing_csv(fig_csv, arm, train)
        cfg = fig.config(fig_csv, 50, "excitation", "hook_tcp", TRUE_PRIORS)
    for run in range(runs + 1):  # the first run warms up and is dropped
        t0 = time.perf_counter()
        identify(chain, train, NOISE)
        t_fit = time.perf_counter() - t0
        t0 = time.perf_counter()
        camp = read_measured_campaign(ours_csv, chain)
        held_out_errors(chain, chain.layout("position"), identify(chain, camp, NOISE).x, held)
        t_e2e = time.perf_counter() - t0
        if run:
            samples["ours_fit"].append(t_fit)
            samples["ours_e2e"].append(t_e2e)
        if fig:
            cal = fig.construct(robot, cfg)
            f_fit = fig.fit(cal)
            t0 = time.perf_counter()
            cal = fig.construct(robot, cfg)
            fig.fit(cal)
            fig.predict(cal, held.Q)
            f_e2e = time.perf_counter() - t0
            if run:
                samples["fig_fit"].append(f_fit)
                samples["fig_e2e"].append(f_e2e)
    out = []
    for label, a, b in (("one fit", "ours_fit", "fig_fit"), ("end to end", "ours_e2e", "fig_e2e")):
        mine = Timing(f"bushing-pin, {label}", tuple(samples[a]), 1)
        peer = Timing(f"FIGAROH excitation, {label}", tuple(samples[b] or samples[a]), 1)
        out.append((label, mine, peer))
    return out


# ---------------------------------------------------------------- TIAGo
def tiago(fig: _Figaroh | None, k: int = 5):
    """Per method: ``(name, parameters (median over folds), CV RMS m, seconds per fit (median))``."""
    urdf = robots_dir() / "tiago_description" / "robots" / "tiago_no_hand.urdf"
    model = load_pin_model(urdf)
    noise = Noise(sigma=1e-3)
    chain1 = Chain(model, Marker("m1", "wrist_ft_tool_link"))
    camp1 = read_measured_campaign(TIAGO_CSV, chain1)
    fold = folds_of(camp1, k, seed=0)  # configurations: one observation each here
    layout = chain1.layout("position")
    rows = []

    def cv(name, fit_fn):
        err, n, secs = np.empty(camp1.n_measurements), [], []
        for f in range(k):
            train, test = np.flatnonzero(fold != f), np.flatnonzero(fold == f)
            t0 = time.perf_counter()
            x, m = fit_fn(train)
            secs.append(time.perf_counter() - t0)
            err[test] = held_out_errors(chain1, layout, x, camp1.subset(test))[0]
            n.append(m)
        rows.append((name, int(np.median(n)), float(np.sqrt(np.mean(err**2))), float(np.median(secs))))

    for cand in (*DEFAULT_CANDIDATES, MAP_CANDIDATE):
        if cand.prior_grid:  # the prior strength chosen inside each training fold (nested)

            def fit_map(train, cand=cand):
                _, fit = select_model(chain1, camp1.subset(train), noise, k=4, candidates=(cand,))
                return fit.x, fit.base_indices.size

            cv(f"bushing-pin {cand.name} (prior by inner 4-fold CV)", fit_map)
        else:

            def fit_one(train, cand=cand):
                fit = identify(chain1, camp1.subset(train), noise, cand.options(FitOptions()))
                return fit.x, fit.base_indices.size

            cv(f"bushing-pin {cand.name}", fit_one)

    def fit_selected(train):
        _, fit = select_model(chain1, camp1.subset(train), noise, k=4, candidates=(*DEFAULT_CANDIDATES, MAP_CANDIDATE))
        return fit.x, fit.base_indices.size

    cv("bushing-pin calibrate fit --cv 4 --map (nested)", fit_selected)
    if fig is not None:
        import pandas as pd

        df = pd.read_csv(TIAGO_CSV)
        robot = fig.robot(urdf)
        poses = {
            "base_pose": [0.0908, 0.08, 0.0, -1.57, 0.0, 0.0],
            "tool_pose": [0.2163, 0.03484, 0.004, 0.0, -1.57, -1.57],
        }
        for method in ("map_cv", "cv_subset", "excitation", "map", "structural"):
            err, n, secs = np.empty(len(df)), [], []
            for f in range(k):
                train, test = np.flatnonzero(fold != f), np.flatnonzero(fold == f)
                csv = os.path.join(fig.tmp.name, "tiago_train.csv")
                df.iloc[train].to_csv(csv, index=False)
                cal = fig.construct(
                    robot, fig.config(csv, len(train), method, "wrist_ft_tool_link", None, poses, TIAGO_JOINTS)
                )
                secs.append(fig.fit(cal))
                P = fig.predict(cal, camp1.Q[test])
                err[test] = np.linalg.norm(P - camp1.points[test], axis=1)
                n.append(len(cal.calib_config["param_name"]))
            rows.append(
                (f"FIGAROH {method}", int(np.median(n)), float(np.sqrt(np.mean(err**2))), float(np.median(secs)))
            )
    return rows


def pose_selection(arm, chain, seeds):
    """Selected vs random poses (position data): predicted and actual held-out RMS."""
    Qc = arm.random_configuration(7, 2000)
    cs = candidate_set(chain, "position", Qc, NOISE)
    layout = chain.layout("position")
    G = observation_jacobian(chain, layout, layout.zeros(), np.array(cs.base_indices), arm.random_configuration(8, 300))
    rng = np.random.default_rng(9)
    target = float(np.mean([expected_rms(cs.blocks[rng.choice(2000, 50, replace=False)], G) for _ in range(50)]))
    needed = poses_needed(cs, G, target, 50, "O1")
    chosen = list(select_poses(cs.scaled, needed, "O1").indices)
    actual = {"selected": [], "random": []}
    for seed in seeds:
        robot = true_robot(chain, seed=seed)
        held = measure(chain, robot, arm.random_configuration(5000 + seed, 200), "position", EXACT, seed)
        for name, Q in (("selected", Qc[chosen]), ("random", arm.random_configuration(1000 + seed, 50))):
            train = measure(chain, robot, Q, "position", NOISE, seed)
            actual[name].append(validate(chain, identify(chain, train, NOISE), train, held).rms_calibrated)
    return needed, target, float(np.median(actual["selected"])), float(np.median(actual["random"]))


def _tiago_table(fig: _Figaroh | None) -> None:
    """Print the real-data table (5-fold CV of the TIAGo campaign)."""
    print("TIAGo motion-capture campaign (real), 5-fold CV, marker 1, the same folds for every method:\n")
    print("| method | parameters (median) | CV RMS | time per fit (median) |")
    print("|---|---:|---:|---:|")
    for name, n, rms, secs in tiago(fig):
        print(f"| {name} | {n} | {rms * 1e3:.2f} mm | {secs * 1e3:.0f} ms |")


def main() -> None:
    """Run the benchmark and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20, help="synthetic seeds (default 20)")
    parser.add_argument("--runs", type=int, default=5, help="interleaved timing runs (default 5)")
    parser.add_argument("--no-tiago", action="store_true", help="skip the real-data section")
    parser.add_argument("--tiago-only", action="store_true", help="only the real-data section")
    add_write_option(parser)
    args = parser.parse_args()
    runs = f"{args.seeds} seeds, {args.runs} interleaved timing runs"
    if args.tiago_only:
        runs = "5 folds, every fit timed once"
    with published("bench_calibration", write=args.write, runs=runs, peers=("figaroh",)) as res:
        _run(args, res)


def _run(args: argparse.Namespace, res: Results) -> None:
    arm = Manipulator.from_urdf()
    chain = Chain.from_manipulator(arm)
    seeds = range(args.seeds)
    try:
        fig = _Figaroh()
        import figaroh

        peer = f"FIGAROH {figaroh.__version__}" if hasattr(figaroh, "__version__") else "FIGAROH"
    except ImportError as exc:
        fig, peer = None, f"FIGAROH not installed ({exc}; pip install -e '.[bench-calibration]')"
    if args.tiago_only:
        res.section("tiago")
        _tiago_table(fig)
        return
    mine = ours(arm, chain, seeds)
    floor = np.median(mine[:, 1])
    print(
        f"Synthetic campaigns: {args.seeds} seeds, 50 poses, 0.05 mm, unknown base and tool frames; Cramer-Rao floor "
        f"(median) {floor * 1e3:.4f} mm:\n"
    )
    print("| position data | held-out RMS (median) | / floor | parameters | fit time (median) |")
    print("|---|---:|---:|---:|---:|")
    print(
        f"| bushing-pin (base parameters, LM) | {np.median(mine[:, 0]) * 1e3:.4f} mm | "
        f"{np.median(mine[:, 0]) / floor:.2f} | {int(np.median(mine[:, 2]))} | {np.median(mine[:, 3]) * 1e3:.0f} ms |"
    )
    footnote = None
    if fig is not None:
        for method in ("excitation", "map", "structural"):
            r = figaroh_synthetic(fig, arm, chain, seeds, method)
            how = "" if method == "structural" else ", true priors"
            line = (
                f"| {peer} `estimation: {{method: {method}}}`{how} | {np.median(r[:, 0]) * 1e3:.4f} mm | "
                f"{np.median(r[:, 0]) / floor:.2f} | {int(np.median(r[:, 1]))} | {np.median(r[:, 2]) * 1e3:.0f} ms |"
            )
            if method == "structural":
                footnote = line
            else:
                print(line)
        print(f"\nFootnote, FIGAROH's default (structural selection):\n{footnote}")
    res.section("time")
    print(f"Time, {args.runs} interleaved runs (seed 0), ratio = FIGAROH's time / ours: median (range):\n")
    print("| what | bushing-pin | FIGAROH excitation | FIGAROH / bushing-pin |")
    print("|---|---:|---:|---:|")
    for label, a, b in timings(fig, arm, chain, args.runs):
        print(
            f"| {label} | {fmt_time(a)} | {fmt_time(b) if fig else '-'} | {fmt_ratio(*speedup(a, b)) if fig else '-'} |"
        )
    if not args.no_tiago:
        res.section("tiago")
        _tiago_table(fig)
    res.section("measurements")
    print(f"bushing-pin, other measurements: held-out RMS / Cramer-Rao floor, median of {args.seeds} seeds:\n")
    print("| measurement | / floor | parameters | time |")
    print("|---|---:|---:|---:|")
    for kind, outliers, loss in (
        ("position", 0.0, "linear"),
        ("pose", 0.0, "linear"),
        ("distance", 0.0, "linear"),
        ("position", 0.05, "huber"),
        ("pose", 0.05, "huber"),
        ("distance", 0.05, "huber"),
    ):
        r = mine if (kind, outliers) == ("position", 0.0) else ours(arm, chain, seeds, kind, outliers, loss)
        tag = f"{kind}{', 5% outliers, huber' if outliers else ''}"
        ratio, n, t = np.median(r[:, 0] / r[:, 1]), int(np.median(r[:, 2])), np.median(r[:, 3]) * 1e3
        print(f"| {tag} | {ratio:.2f} | {n} | {t:.0f} ms |")
    needed, target, sel, rand = pose_selection(arm, chain, seeds)
    print(
        f"\nPose selection (O1, greedy + exchange, 2000 candidates): {needed} selected poses reach the "
        f"Cramer-Rao RMS of 50 random poses ({target * 1e3:.4f} mm): {50 - needed} fewer. Actual held-out RMS "
        f"(median over the seeds): {needed} selected {sel * 1e3:.4f} mm, 50 random {rand * 1e3:.4f} mm"
    )


if __name__ == "__main__":
    main()
