"""The simulator's console script: signals handled before MuJoCo's import (rcm_node_tools)."""

from rcm_node_tools import run_node


def sim_node() -> int:
    return run_node("iiwa_sim.sim_node")
