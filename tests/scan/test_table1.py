"""Table 1 reproduction: the paper's rows and the ERRATA item 7 facts, recomputed independently."""

from __future__ import annotations

import numpy as np

from bushing_pin.scan.table1 import reproduce_table1
from bushing_pin.scene.bushing import TABLE1_MODEL_DIRECTION, TABLE1_MODEL_POINT, TABLE1_ROS_DIRECTION, TABLE1_ROS_POINT


def test_table1(arm):
    report = reproduce_table1(arm)
    ros, model, ours, truth = report.rows
    a = np.array(TABLE1_ROS_DIRECTION) / np.linalg.norm(TABLE1_ROS_DIRECTION)
    b = np.array(TABLE1_MODEL_DIRECTION) / np.linalg.norm(TABLE1_MODEL_DIRECTION)
    assert abs(ros.offset_angle_deg - np.degrees(np.arccos(a @ b))) < 1e-6
    assert abs(ros.offset_angle_deg - 0.2105) < 1e-4  # ERRATA 7 (printed 0.21088)
    y = np.array(TABLE1_ROS_POINT) - np.array(TABLE1_MODEL_POINT)
    assert abs(ros.point_to_model_axis - np.linalg.norm(np.cross(y, b))) < 1e-12
    assert ros.point_to_model_axis < 2e-6  # the ROS point lies on the model axis
    assert model.offset_angle_deg == 0.0 and truth.point_to_model_axis == 0.0
    # ours: noise-free scan of the model with the paper's settings
    assert report.scan.n_profiles == 39 and report.scan.n_effective == 15 and len(report.scan.points) == 9540
    assert ours.offset_angle_deg < 1e-6 and ours.point_to_model_axis < 1e-9
    assert abs(ours.radius - model.radius) < 1e-9
    text = report.text()
    assert "9540" in text and "0.21088" in text and "ERRATA 7" in text
