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


@pytest.fixture(scope="session", autouse=True)
def _own_runtime_directory(tmp_path_factory):
    """Every autopilot the suite starts publishes where it listens (sailcommon.vehicle_links) here, not in the
    user's runtime directory, so a test never finds a vehicle the user runs (or another test's)."""
    import os

    previous = os.environ.get("XDG_RUNTIME_DIR")
    os.environ["XDG_RUNTIME_DIR"] = str(tmp_path_factory.mktemp("runtime"))
    yield
    if previous is None:
        os.environ.pop("XDG_RUNTIME_DIR", None)
    else:
        os.environ["XDG_RUNTIME_DIR"] = previous
