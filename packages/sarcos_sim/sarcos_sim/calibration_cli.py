"""``geograsp calibrate collect-torques``.

TORQUES.csv from the simulated arm with perturbed link masses.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from geograsp_core.arm_model import load_arm_model
from geograsp_core.dynamics import mass_parameter_vector
from geograsp_core.errors import CliError
from geograsp_core.gravity_identification import GravityModel, write_torques


def cmd_collect_torques(args: argparse.Namespace) -> int:
    from .gravity_data import (
        collect_static_torques,
        perturbed_arm,
    )  # PyBullet: only when the command runs

    if args.poses < 1:
        raise CliError(f"--poses must be positive, got {args.poses}")
    if not (args.noise >= 0 and args.mass_error >= 0):
        raise CliError("--noise and --mass-error must be >= 0")
    rng = np.random.default_rng(args.seed)
    true_arm = perturbed_arm(load_arm_model(), rng, args.mass_error)
    Q, TAU = collect_static_torques(true_arm, args.poses, rng, args.noise)
    write_torques(Path(args.out), Q, TAU)
    print(
        f"wrote {args.out}: {args.poses} static poses of an arm whose link masses differ from the"
        f" config by {args.mass_error:.0%} (1 sigma), torque noise {args.noise:g} N m"
    )
    if args.truth:
        GravityModel(np.array([0.0, 0.0, -9.81]), mass_parameter_vector(true_arm)).save(
            Path(args.truth)
        )
        print(f"wrote {args.truth}: the simulated arm's true mass parameters")
    return 0


def register_collect_torques(subparsers) -> None:
    p = subparsers.add_parser(
        "collect-torques", help="TORQUES.csv from the simulated arm held static"
    )
    p.add_argument("--out", required=True, metavar="TORQUES.csv")
    p.add_argument("--poses", type=int, default=80, help="static poses (default 80)")
    p.add_argument(
        "--mass-error", type=float, default=0.15, help="relative link-mass error of the true arm"
    )
    p.add_argument("--noise", type=float, default=0.05, help="torque noise (N m, default 0.05)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--truth", metavar="GRAVITY.yaml", help="also write the true parameters")
    p.set_defaults(func=cmd_collect_torques)
