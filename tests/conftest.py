"""Shared fixtures: simulators are built once per session (model compile ~50 ms)."""

import pytest

from gaitopt.simulation import WalkSimulator, walk_metrics


@pytest.fixture(scope="session")
def toed_sim():
    return WalkSimulator("toed")


@pytest.fixture(scope="session")
def flat_sim():
    return WalkSimulator("flat")


def walk(sim, x, perturbation=None) -> dict:
    """Metrics of one walk of design x (deg)."""
    return walk_metrics(sim.walk(x, perturbation))


def hold(sim, perturbation=None):
    """The trajectory of the robot holding its home pose (legs straight) for a whole walk, and its metrics."""
    traj = sim.simulate(sim.hold_controls(), perturbation)
    return traj, walk_metrics(traj)


class CliOutcome:
    def __init__(self, returncode, stdout, stderr):
        self.returncode, self.stdout, self.stderr = returncode, stdout, stderr


def cli_in_process(capsys, *args) -> CliOutcome:
    """Run `gaitopt ARGS...` in this process (fast): its exit status and captured output."""
    from gaitopt.cli.main import main

    try:
        code = main(list(args))
    except SystemExit as exc:  # argparse's usage errors
        code = exc.code
    captured = capsys.readouterr()
    return CliOutcome(code, captured.out, captured.err)


@pytest.fixture
def run_cli(capsys):
    """`run_cli(*args)`: the gaitopt command line, in this process."""
    return lambda *args: cli_in_process(capsys, *args)
