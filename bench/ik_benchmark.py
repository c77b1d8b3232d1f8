#!/usr/bin/env python3
"""Inverse kinematics benchmark on the TRAC-IK protocol.

Random in-limit configurations give target poses of DH frame 7; a pose counts as solved when a
solver returns an in-limit configuration whose frame 7 is within 1e-5 m and 1e-5 rad of the target.

    .venv/bin/python bench/ik_benchmark.py [--poses 10000] [--ikpy-poses 300 | 0] [--seed 0]

Solvers, on the same poses in one run, each seeded with the home configuration:
- geograsp: ``kinematics.ik_nearest(T, q_home)`` (analytic, all branches, feasible-psi intervals);
- geograsp-at-psi: ``kinematics.ik(T, psi)``, the closed form alone: every branch at the pose's own
  elbow angle (what a controller that tracks psi calls), the solution nearest the true one;
- pybullet: ``calculateInverseKinematics`` once, with its defaults (damped least squares, 20
  iterations);
- pybullet-iterated: the same call repeated from its last answer (up to 50 calls of 100 iterations,
  residual 1e-12) until the pose is reached. (Passing PyBullet the joint limits selects its
  null-space variant, which pulls towards the rest pose and reached none of the poses to 1e-5 in a
  trial run, so both rows use the plain solver; an answer outside the limits counts as a failure.)
- ikpy: ``Chain.inverse_kinematics_frame`` on the generated URDF (scipy optimisation); it is slow,
  so it runs on the first ``--ikpy-poses`` poses.
Prints success rate, median and p99 time per solve (us), and the worst error of the solved poses,
plus the ratios to geograsp. Timing covers the solver call only.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from geograsp_core import kinematics as k
from geograsp_core.arm_model import load_arm_model
from geograsp_core.transforms import matrix_to_quaternion

TOLERANCE = 1e-5


def pose_error(q, T, arm) -> tuple[float, float]:
    """(position error m, rotation error rad) of fk(q) against T."""
    F = k.fk(q, arm)
    dp = float(np.linalg.norm(F[:3, 3] - T[:3, 3]))
    R = F[:3, :3].T @ T[:3, :3]
    axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    angle = math.atan2(
        0.5 * float(np.linalg.norm(axis)), 0.5 * (float(np.trace(R)) - 1.0)
    )  # exact near 0
    return dp, angle


class Result:
    def __init__(self, name: str) -> None:
        self.name = name
        self.times: list[float] = []
        self.solved = 0
        self.tried = 0
        self.worst_position = 0.0
        self.worst_rotation = 0.0

    def add(self, seconds: float, q, T, arm) -> None:
        self.tried += 1
        self.times.append(seconds)
        if q is None or not np.all(np.isfinite(q)) or not arm.within_limits(q, margin=-1e-9):
            return
        dp, dr = pose_error(q, T, arm)
        if dp <= TOLERANCE and dr <= TOLERANCE:
            self.solved += 1
            self.worst_position = max(self.worst_position, dp)
            self.worst_rotation = max(self.worst_rotation, dr)

    def row(self, reference: "Result | None") -> str:
        t = np.array(self.times) * 1e6
        median, p99 = float(np.median(t)), float(np.percentile(t, 99))
        ratio = (
            f"{median / float(np.median(np.array(reference.times) * 1e6)):8.1f}x"
            if reference
            else "       -"
        )
        return (
            f"{self.name:<20}{self.tried:>7}{100.0 * self.solved / self.tried:>9.2f}"
            f" %{median:>11.1f}"
            f"{p99:>11.1f}{ratio}{self.worst_position:>12.2e}{self.worst_rotation:>12.2e}"
        )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=10000)
    parser.add_argument(
        "--ikpy-poses", type=int, default=300, help="poses for ikpy (slow); 0 skips it"
    )
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    arm = load_arm_model()
    rng = np.random.default_rng(args.seed)
    configs = [rng.uniform(arm.lower, arm.upper) for _ in range(args.poses)]
    targets = [k.fk(q, arm) for q in configs]
    names = ("geograsp", "geograsp-at-psi", "pybullet", "pybullet-iterated") + (
        ("ikpy",) if args.ikpy_poses else ()
    )
    results = {name: Result(name) for name in names}

    for T in targets:
        start = time.perf_counter()
        try:
            q = k.ik_nearest(T, arm.home, arm).q
        except k.KinematicsError:
            q = None
        results["geograsp"].add(time.perf_counter() - start, q, T, arm)
    # the closed form alone: every branch at the pose's own elbow angle (what a tracking controller
    # calls)
    for q_true, T in zip(configs, targets):
        psi = k.arm_angle(q_true, arm)
        start = time.perf_counter()
        solutions = k.ik(T, psi, model=arm)
        took = time.perf_counter() - start
        best = min(solutions, key=lambda q: float(np.abs(q - q_true).max())) if solutions else None
        results["geograsp-at-psi"].add(took, best, T, arm)

    _run_pybullet(arm, targets, results)
    if args.ikpy_poses:
        _run_ikpy(arm, targets[: args.ikpy_poses], results["ikpy"])

    print(
        f"{len(targets)} poses from random in-limit configurations (seed {args.seed}); solved = in"
        f" limits and within {TOLERANCE:g} m / {TOLERANCE:g} rad"
    )
    print(
        f"{'solver':<20}{'poses':>7}{'success':>11}{'median us':>11}{'p99 us':>11}{'vs ours':>9}"
        f"{'max pos err':>12}{'max rot err':>12}"
    )
    ours = results["geograsp"]
    for name, result in results.items():
        print(result.row(None if name == "geograsp" else ours))
    print("('vs ours' is the ratio of median times: how many times slower than geograsp)")
    return 0


def _run_pybullet(arm, targets, results) -> None:
    from geograsp_core.quiet_import import import_quietly
    from sarcos_sim.urdf import write_urdf

    pybullet = import_quietly("pybullet")  # without its build-time banner

    client = pybullet.connect(pybullet.DIRECT)
    path = write_urdf(Path(tempfile.mkdtemp()) / "sarcos.urdf", arm)
    body = pybullet.loadURDF(str(path), useFixedBase=True, physicsClientId=client)
    joints = {
        pybullet.getJointInfo(body, j, physicsClientId=client)[1].decode(): j
        for j in range(pybullet.getNumJoints(body, physicsClientId=client))
    }
    links = {
        pybullet.getJointInfo(body, j, physicsClientId=client)[12].decode(): j
        for j in range(pybullet.getNumJoints(body, physicsClientId=client))
    }
    arm_joints = [joints[n] for n in arm.joint_names]
    movable = [
        j
        for j in range(pybullet.getNumJoints(body, physicsClientId=client))
        if pybullet.getJointInfo(body, j, physicsClientId=client)[2] != pybullet.JOINT_FIXED
    ]
    index = [movable.index(j) for j in arm_joints]
    ee = links["dh_frame_7"]

    def reset(q) -> None:
        for j, value in zip(arm_joints, q):
            pybullet.resetJointState(body, j, float(value), physicsClientId=client)

    def solve(T, iterations=None, residual=None):
        kwargs = {"physicsClientId": client}
        if iterations is not None:
            kwargs.update(maxNumIterations=iterations, residualThreshold=residual)
        sol = pybullet.calculateInverseKinematics(
            body, ee, T[:3, 3].tolist(), matrix_to_quaternion(T[:3, :3]), **kwargs
        )
        return np.array([sol[i] for i in index])

    for T in targets:
        reset(arm.home)
        start = time.perf_counter()
        q = solve(T)
        results["pybullet"].add(time.perf_counter() - start, q, T, arm)

        reset(arm.home)
        elapsed = 0.0
        for _ in range(50):
            start = time.perf_counter()
            q = solve(T, 100, 1e-12)
            elapsed += time.perf_counter() - start
            dp, dr = pose_error(q, T, arm)
            if dp <= TOLERANCE and dr <= TOLERANCE:
                break
            reset(q)
        results["pybullet-iterated"].add(elapsed, q, T, arm)
    pybullet.disconnect(client)


def _run_ikpy(arm, targets, result: Result) -> None:
    from ikpy.chain import Chain

    from sarcos_sim.urdf import write_urdf

    path = write_urdf(Path(tempfile.mkdtemp()) / "sarcos.urdf", arm)
    # the path from the base to DH frame 7, alternating link and joint names
    elements = ["base_link"]
    for i, joint in enumerate(arm.joint_names, start=1):
        elements += [joint, f"link_{i}", f"dh_frame_{i}_joint", f"dh_frame_{i}"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        chain = Chain.from_urdf_file(str(path), base_elements=elements, last_link_vector=None)
    names = [link.name for link in chain.links]
    arm_index = [names.index(n) for n in arm.joint_names]
    mask = [i in arm_index for i in range(len(names))]
    chain.active_links_mask = np.array(mask)
    initial = np.zeros(len(names))
    initial[arm_index] = arm.home
    tip = chain.links[-1].name
    # ikpy's URDF reader continues the chain past dh_frame_7 into the fixed palm frame; its target
    # is therefore the palm pose that puts frame 7 at T (the palm is rigid on frame 7).
    to_tip = arm.hand.palm if tip == "palm_joint" else np.eye(4)
    for T in targets:
        start = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sol = chain.inverse_kinematics_frame(
                T @ to_tip, initial_position=initial, orientation_mode="all"
            )
        elapsed = time.perf_counter() - start
        result.add(elapsed, np.array([sol[i] for i in arm_index]), T, arm)
    if result.tried:
        print(
            f"(ikpy chain: {len(names)} links from base_link to {tip}; {sum(mask)} active)",
            file=sys.stderr,
        )


if __name__ == "__main__":
    sys.exit(main())
