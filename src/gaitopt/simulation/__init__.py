"""The walk simulation: 4.8 s of a gait in MuJoCo, measured as the paper measures it."""

from .walk import FULL_SAMPLES, SAMPLE_S, Perturbation, SimSettings, WalkResult, WalkSimulator

__all__ = ["FULL_SAMPLES", "SAMPLE_S", "Perturbation", "SimSettings", "WalkResult", "WalkSimulator"]
