"""The description package: named poses, problem files (poses by name, a base problem, errors that
name the file and field), the scene shapes' colours shared by simulator and planner."""

import numpy as np
import pytest

from iiwa_needle_description import (
    ROLE_RGBA,
    DescriptionError,
    ProblemError,
    load_problem_file,
    named_pose,
    named_poses,
)
from rcm_planner.core import load_problem


def test_named_poses_are_the_problems_configurations():
    assert {"seed_start", "seed_goal", "home"} <= set(named_poses())
    strict, patient = load_problem_file("seed_strict"), load_problem_file("seed_patient")
    np.testing.assert_array_equal(strict.start.q, named_pose("seed_start"))
    np.testing.assert_array_equal(strict.goal.q, named_pose("seed_goal"))
    np.testing.assert_array_equal(patient.home, named_pose("home"))
    np.testing.assert_allclose(np.degrees(strict.start.raw), [26, 27, 22, -51, -23, 62, -41])
    with pytest.raises(DescriptionError, match="unknown pose 'nowhere'; known: home"):
        named_pose("nowhere")
    copy = named_pose("home")
    copy[0] = 9.0
    assert named_pose("home")[0] == 0.3


def test_a_base_problem_gives_every_key_the_file_does_not():
    strict, patient = load_problem("seed_strict"), load_problem("seed_patient")
    assert patient.name == "seed_patient" and repr(patient.constraint) == repr(strict.constraint)
    assert patient.checks == strict.checks and len(patient.obstacles) == 2 and not strict.obstacles
    assert patient.home is not None and strict.home is None


@pytest.mark.parametrize(
    "text, expected",
    [
        (
            "rcm: {point: [0, 0, 1]}\nstart: {pose: seed_start}\ngoal: {pose: nowhere}\n",
            "goal: unknown pose 'nowhere'",
        ),
        (
            "rcm: {point: [0, 0, 1]}\nstart: {q: [0, 0, 0]}\ngoal: {pose: seed_goal}\n",
            "start.q must be 7",
        ),
        (
            "rcm: {point: [0, 0, 1]}\nstart: {pose: seed_start, q: [0, 0, 0, 0, 0, 0, 0]}\ngoal: "
            "{pose: home}\n",
            "give one of 'pose' and 'q'",
        ),
        (
            "rcm: {point: [0, 0, 1]}\nstart: {pose: home}\ngoal: {pose: home}\nobstacle: []\n",
            "unknown keys ['obstacle']",
        ),
        ("start: {pose: home}\ngoal: {pose: home}\n", "needs an 'rcm' section"),
        ("base: no_such_problem\n", "problem 'no_such_problem' not found"),
        ("base: SELF\n", "form a cycle"),
    ],
    ids=["pose", "angles", "pose and q", "misspelt key", "no rcm", "no base", "cycle"],
)
def test_bad_problem_files_name_the_file_and_field(tmp_path, text, expected):
    path = tmp_path / "bad.yaml"
    path.write_text(text.replace("SELF", str(path)))
    with pytest.raises(
        ProblemError, match=expected.replace("(", r"\(").replace("[", r"\[")
    ) as error:
        load_problem_file(path)
    assert "bad.yaml" in str(error.value)


def test_patient_and_obstacle_colours_are_defined_once():
    shapes = load_problem_file("seed_patient").shapes
    assert {s.name: s.rgba for s in shapes} == {
        "table": ROLE_RGBA["obstacle"],
        "torso": ROLE_RGBA["patient"],
    }
    assert ROLE_RGBA["patient"][3] < 1.0  # translucent: the needle inside shows
