"""Models saved as YAML: one save and load for the calibration and gravity models."""

from __future__ import annotations

import numpy as np
import pytest

from geograsp_core.arm_model import load_arm_model
from geograsp_core.dynamics import mass_parameter_vector
from geograsp_core.gravity_identification import GravityIdentificationError, GravityModel
from geograsp_core.kinematic_calibration import CalibrationError, nominal_parameters

ARM = load_arm_model()


def test_models_round_trip_through_yaml_and_a_bad_file_names_itself(tmp_path):
    """Models round-trip through YAML, and a bad file names itself.

    Pass: a gravity model and a kinematic parameter set saved (with a report section) load back
    equal; an unreadable or unparsable file raises the model's own error naming the path and what
    it should have been.
    """
    gravity = GravityModel(np.array([0.0, 0.0, -9.81]), mass_parameter_vector(ARM))
    gravity.save(tmp_path / "g.yaml", extra={"report": {"rms": 0.1}})
    back = GravityModel.load(tmp_path / "g.yaml")
    assert np.array_equal(back.gravity, gravity.gravity) and np.allclose(back.phi, gravity.phi)
    params = nominal_parameters(ARM, tool=(0.01, 0.0, 0.2))
    params.save(tmp_path / "k.yaml")
    assert np.allclose(type(params).load(tmp_path / "k.yaml").tool, params.tool)
    with pytest.raises(GravityIdentificationError, match="missing.yaml: cannot read the gravity"):
        GravityModel.load(tmp_path / "missing.yaml")
    (tmp_path / "bad.yaml").write_text("gravity: [0, 0\n")
    with pytest.raises(CalibrationError, match="bad.yaml: cannot read the calibration"):
        type(params).load(tmp_path / "bad.yaml")
