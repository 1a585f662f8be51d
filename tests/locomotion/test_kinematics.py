"""Leg kinematics, eqs. (19)-(25): IK then FK round trip, eq. (19) itself, stroke errors."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from locomotion import RobotModel, UnreachableError, forward_kinematics, inverse_kinematics
from locomotion.kinematics import _rotation_derivatives, check_strokes, leg_angles, leg_rotation


def _random_feet(model: RobotModel, n: int, seed: int) -> np.ndarray:
    """Feasible feet (n, 6, 3) in leg frames: anywhere in the annulus, swing height 0..lift."""
    rng = np.random.default_rng(seed)
    radius = np.sqrt(rng.uniform(model.omega_min_m**2, model.omega_max_m**2, (n, 6)))
    angle = rng.uniform(-np.pi, np.pi, (n, 6))
    feet_b = np.empty((n, 6, 3))
    feet_b[..., 0] = model.hips[:, 0] + radius * np.cos(angle)
    feet_b[..., 1] = model.hips[:, 1] + radius * np.sin(angle)
    feet_b[..., 2] = -model.hip_height_m + rng.uniform(0.0, model.lift_height_m, (n, 6))
    return model.feet_in_leg_frames(feet_b)


def _naive_lengths(model: RobotModel, feet_l: np.ndarray) -> np.ndarray:
    """Eq. (19) read literally, one foot at a time: R = R_y(a) R_z(b) from eqs. (20)-(22),
    S = L_F T F_S = foot + R s_f, p = |S - U|; written here, not taken from the module."""
    out = np.empty(feet_l.shape)
    for idx in np.ndindex(feet_l.shape[:-1]):
        x, y, z = feet_l[idx]
        p_i = float(np.sqrt(x * x + y * y + z * z))
        a, b = np.arctan2(-z, x), np.arcsin(y / p_i)
        r_y = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
        r_z = np.array([[np.cos(b), -np.sin(b), 0], [np.sin(b), np.cos(b), 0], [0, 0, 1]])
        rot = r_y @ r_z
        assert np.allclose(p_i * rot[:, 0], feet_l[idx])  # eq. (19)'s translation is the foot
        out[idx] = [
            p_i,
            np.linalg.norm(feet_l[idx] + rot @ model.s2_f - model.u2_l),
            np.linalg.norm(feet_l[idx] + rot @ model.s3_f - model.u3_l),
        ]
    return out


def test_ik_matches_the_literal_eq19_on_every_leg(model: RobotModel) -> None:
    feet_l = _random_feet(model, 40, seed=5)
    assert np.abs(inverse_kinematics(model, feet_l) - _naive_lengths(model, feet_l)).max() < 1e-12
    # Hand-computed: a foot straight down its leg frame's x axis (alpha = beta = 0, R = I)
    # puts S at p_i e_x + s_f, so p_j = |p_i e_x + s2_f - u2| with no trigonometry at all.
    p_i = 0.5 * (model.strokes[0, 0] + model.strokes[0, 1])
    lengths = inverse_kinematics(model, np.array([[p_i, 0.0, 0.0]]))[0]
    axis = np.array([p_i, 0.0, 0.0])
    expected = [p_i, *(np.linalg.norm(axis + s - u) for s, u in
                       ((model.s2_f, model.u2_l), (model.s3_f, model.u3_l)))]  # fmt: skip
    assert np.allclose(lengths, expected, atol=1e-12)
    # The shipped S joints sit in the leg's x-y plane (z = 0), which hides the e3 column of R:
    # a mechanism with them off that plane must follow eq. (19) as well.
    skewed = replace(model, s2_f=model.s2_f + [0, 0, 0.04], s3_f=model.s3_f - [0, 0, 0.03])
    assert np.abs(inverse_kinematics(skewed, feet_l) - _naive_lengths(skewed, feet_l)).max() < 1e-12


def test_rotation_derivatives_are_the_derivatives(model: RobotModel) -> None:
    # Central differences of eq. (19)'s rotation: the Jacobian FK's Newton steps rely on.
    alpha, beta = np.array([0.3, -1.1, 2.0]), np.array([0.2, -0.4, 0.7])
    d_a, d_b = _rotation_derivatives(alpha, beta)
    h = 1e-6
    num_a = (leg_rotation(alpha + h, beta) - leg_rotation(alpha - h, beta)) / (2 * h)
    num_b = (leg_rotation(alpha, beta + h) - leg_rotation(alpha, beta - h)) / (2 * h)
    assert np.abs(d_a - num_a).max() < 1e-8 and np.abs(d_b - num_b).max() < 1e-8


def test_fk_newton_converges_quadratically(model: RobotModel) -> None:
    # With the exact Jacobian, Newton from alpha = beta = 0 is at machine precision within a few
    # steps over the whole workspace; a wrong Jacobian still converges, but linearly.
    feet_l = _random_feet(model, 500, seed=6)
    back = forward_kinematics(model, inverse_kinematics(model, feet_l), iterations=6)
    assert np.abs(back - feet_l).max() < 1e-9


def test_ik_then_fk_round_trip_every_leg(model: RobotModel) -> None:
    feet_l = _random_feet(model, 2000, seed=1)
    lengths = inverse_kinematics(model, feet_l)
    check_strokes(model, lengths, np.arange(len(lengths)) * 1e-3)  # all feasible
    back = forward_kinematics(model, lengths)
    per_leg = np.abs(back - feet_l).max(axis=(0, 2))  # worst error of each of the six legs
    assert per_leg.shape == (6,) and (per_leg < 1e-6).all(), per_leg
    # Each leg's feet really span its workspace (a round trip of one repeated foot proves little).
    assert (np.ptp(feet_l, axis=0) > 0.05).all()


def test_eq19_transform_reproduces_the_foot(model: RobotModel) -> None:
    feet_l = _random_feet(model, 50, seed=2)
    p_i, alpha, beta = leg_angles(feet_l)
    rot = leg_rotation(alpha, beta)
    # Eq. (19)'s translation column is p_i (cos a cos b, sin b, -sin a cos b).
    translation = p_i[..., None] * np.stack(
        [np.cos(alpha) * np.cos(beta), np.sin(beta), -np.sin(alpha) * np.cos(beta)], axis=-1
    )
    assert np.allclose(translation, feet_l, atol=1e-12)
    assert np.allclose(rot @ np.swapaxes(rot, -1, -2), np.eye(3), atol=1e-12)


def test_leg_frames_round_trip(model: RobotModel) -> None:
    feet_b = np.random.default_rng(3).normal(size=(10, 6, 3))
    assert np.allclose(model.feet_from_leg_frames(model.feet_in_leg_frames(feet_b)), feet_b)


def test_unreachable_foot_names_leg_and_time(model: RobotModel) -> None:
    feet_l = _random_feet(model, 5, seed=4)
    feet_l[3, 4] = [1.5, 0.0, 0.0]  # RRF, 1.5 m below its U1: beyond p1's stroke
    lengths = inverse_kinematics(model, feet_l)
    times = np.arange(5) * 1e-3
    with pytest.raises(UnreachableError, match=r"leg RRF at t=0\.003 s: p1"):
        check_strokes(model, lengths, times)


def test_neutral_stance_inside_strokes(model: RobotModel) -> None:
    feet_b = np.column_stack([model.neutral_feet, np.full(6, -model.hip_height_m)])
    lengths = inverse_kinematics(model, model.feet_in_leg_frames(feet_b))
    assert np.all(lengths > model.strokes[:, 0]) and np.all(lengths < model.strokes[:, 1])
    # Mirror symmetry: left and right legs have equal lengths (p2 and p3 swap).
    assert np.allclose(lengths[0, 0], lengths[1, 0]) and np.isclose(lengths[0, 1], lengths[1, 2])
