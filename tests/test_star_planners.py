"""The star planners on the demo's scene: shorter search paths than RRT's over seeds, an
improvement budget of their own after the first solution (the kernel and the Python reference
alike), and the figures that report it."""

from dataclasses import replace
from statistics import median

import pytest

from rcm_planner.core import PlannerSettings, PlanRequest, RcmPlanner
from rcm_planner.core.metrics import path_length
from rcm_planner.demo.comparison import STARS, comparison_sentences, shortest_possible

SEEDS = range(1, 8)  # the demo's comparison seeds


@pytest.fixture(scope="module")
def planner():
    return RcmPlanner(PlannerSettings.load())  # seed_patient: the demo's scene


def plan(planner, name, seed, **request):
    p = planner.problem
    result = planner.plan(
        PlanRequest(planner=name, start=p.start, goal=p.goal, seed=seed, **request)
    )
    assert result.success, result.message
    return result


def cost(result) -> float:
    """The search path's cost: its length plus the rest of the way to the goal."""
    return result.metrics.search_path_length + result.metrics.distance_to_goal


def assert_improved_for_their_budget(planner, result):
    settings, search = planner.settings.planners[result.planner], result.search
    assert 0 < search.first_solution_iteration < search.iterations
    assert search.iterations == max(
        settings.max_iterations, search.first_solution_iteration + settings.improvement_iterations
    )
    assert search.first_solution_cost >= cost(result) - 1e-12  # never worse


def test_star_search_paths_are_shorter_than_rrts_over_the_demos_seeds(planner):
    costs = {name: [cost(plan(planner, name, seed)) for seed in SEEDS] for name in ("rrt", *STARS)}
    for name in STARS:
        assert median(costs[name]) < median(costs["rrt"]), costs
    assert min(min(values) for values in costs.values()) >= shortest_possible(planner.problem)


@pytest.mark.parametrize("kernel", ["native", "python"])
@pytest.mark.parametrize("name", STARS)
def test_star_planners_go_on_improving_after_their_first_solution(planner, kernel, name):
    if kernel == "python":
        planner = RcmPlanner(replace(planner.settings, kernel="python"), planner.robot)
    result = plan(planner, name, seed=2)
    assert_improved_for_their_budget(planner, result)
    metrics, search = result.metrics, result.search
    assert metrics.search_path_length == pytest.approx(path_length(search.path), abs=1e-12)
    assert metrics.first_solution_cost == search.first_solution_cost
    assert metrics.first_solution_iteration == search.first_solution_iteration


def test_a_requests_max_iterations_bounds_the_improvement_too(planner):
    search = plan(planner, "rrt_star", seed=2, max_iterations=400).search
    assert search.iterations == 400 and search.first_solution_iteration < 400


def test_the_other_planners_return_their_first_solution(planner):
    for name in ("rrt", "rrt_connect"):
        result = plan(planner, name, seed=1)
        metrics = result.metrics
        assert metrics.first_solution_cost == pytest.approx(
            metrics.search_path_length + metrics.distance_to_goal, abs=1e-12
        )
        assert result.search.iterations == result.search.first_solution_iteration


@pytest.mark.parametrize("value", [-1, 1.5, True, 10**7])
def test_a_bad_improvement_budget_is_refused_naming_it(value):
    values = PlannerSettings.load().as_dict()
    values["planners"]["rrt_star"]["improvement_iterations"] = value
    with pytest.raises(ValueError, match="planners.rrt_star.improvement_iterations must be"):
        PlannerSettings.from_dict(values)


def test_the_comparisons_sentences_follow_the_numbers():
    def row(name, first, search):
        return {
            "planner": name,
            "first_solution_cost": first,
            "search_cost": search,
            "gain": first - search,
            "returned_cost": 0.9,
        }

    star = {"improvement_iterations": 300, "goal_bias": 0.7}
    rows = [
        row("rrt", 0.96, 0.96),
        row("rrt_star", 0.92, 0.91),
        row("informed_rrt_star", 0.92, 0.90),
    ]
    said = comparison_sentences(rows, 0.8964, star)
    assert "find shorter paths than RRT: 0.9100 and 0.9000 rad against 0.9600 rad" in said
    assert "they gained 0.0100 and 0.0200 rad" in said and "70% of their samples" in said
    rows[1]["search_cost"] = 0.97
    assert "do NOT find shorter paths than RRT" in comparison_sentences(rows, 0.8964, star)
