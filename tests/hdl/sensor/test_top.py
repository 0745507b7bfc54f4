"""SensorTop takes the obstacle pipeline's camera as a parameter: a Camera, or None."""

import pytest
from amaranth.hdl import Shape
from amaranth.lib.wiring import Out

from ridgeflow.golden.obstacle.scene import default_camera
from ridgeflow.hdl.sensor.top import SensorTop
from ridgeflow.sim.toolchain.designs import sensor_camera

W, H = 32, 24


def _top(camera):
    top = SensorTop("paper", W, H, "onchip", camera=camera)
    top._MustUse__silence = True
    return top


def test_the_camera_given_is_the_obstacle_pipelines():
    camera = default_camera(W, H)
    top = _top(camera)
    assert top.sensor.obstacles is not None and top.sensor.obstacles.camera == camera
    assert "m_axis_mask_tdata" in top.signature.members


def test_without_a_camera_there_is_no_obstacle_pipeline():
    top = _top(None)
    assert top.sensor.obstacles is None
    assert "m_axis_mask_tdata" not in top.signature.members


def test_a_camera_by_name_is_refused():
    with pytest.raises(TypeError, match="camera must be an obstacle-model Camera or None, "
                                        "not 'default'"):
        SensorTop("paper", W, H, "onchip", camera="default")


def test_the_toolchain_resolves_default_and_passes_cameras_through(tmp_path):
    camera = default_camera(W, H)
    assert sensor_camera("default", W, H) == camera
    assert sensor_camera(camera, W, H) is camera
    assert sensor_camera(None, W, H) is None
    path = tmp_path / "camera.json"
    path.write_text('{"focal_px": 40, "cx": 15.5, "cy": 11.5, "height_m": 0.5, '
                    '"pitch_deg": 10}')
    assert sensor_camera(str(path), W, H).focal_px == 40


def test_the_interrupt_is_a_vivado_interrupt_interface():
    """``irq`` is an output port of its own interface: Vivado's level-high interrupt."""
    top = _top(None)
    member = top.signature.members["irq"]
    assert member.flow == Out and Shape.cast(member.shape).width == 1
    irq = [b for b in top.interfaces() if "irq" in b.ports]
    assert len(irq) == 1 and irq[0].ports == {"irq": "INTERRUPT"}
    assert irq[0].vlnv == ("xilinx.com", "signal", "interrupt", "1.0")
    assert irq[0].mode == "master" and irq[0].parameters == {"SENSITIVITY": "LEVEL_HIGH"}
    assert top.port_attributes()["irq"] == {
        "X_INTERFACE_INFO": "xilinx.com:signal:interrupt:1.0 irq INTERRUPT",
        "X_INTERFACE_PARAMETER": "XIL_INTERFACENAME irq, SENSITIVITY LEVEL_HIGH"}
