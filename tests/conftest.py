import json
from pathlib import Path

import pytest

from sitl.model import BoatModel, Wave

DATA = Path(__file__).parent / "data"


def load_reference(name: str) -> dict:
    return json.loads((DATA / name).read_text())


def case_inputs(case: dict) -> dict:
    """The keyword arguments of BoatModel.derivatives/step for one reference case."""
    return {
        "rudder_ref_rad": case["rudder_ref"],
        "sail_ref_rad": case["sail_ref"],
        "wind_xy_m_s": (case["wind"]["x"], case["wind"]["y"]),
        "wave": Wave(
            length_m=case["wave"]["length"],
            direction_rad=case["wave"]["direction"],
            amplitude_m=case["wave"]["amplitude"],
        ),
    }


@pytest.fixture(scope="session")
def model() -> BoatModel:
    """The reference boat with the default (fastest available) backend."""
    return BoatModel()


@pytest.fixture(scope="session")
def vm_model() -> BoatModel:
    """The reference boat on CasADi's interpreter, the backend with no compiler."""
    return BoatModel(backend="vm")
