"""Physics of the fleet core: hover, free fall, energy, rotations, spray depletion, ground."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agri_common.types import GRAVITY_MPS2, ControlCommand
from agri_common.vehicle import VehicleParams
from agri_sim.disturbance import DisturbanceConfig
from agri_sim.dynamics import NC, PlantParams, body_z_world, dynamics, euler_rates
from agri_sim.errors import SimCommandError, SimConfigError
from agri_sim.fleet import FleetSim, SimConfig

CALM = DisturbanceConfig.calm()


def _cmd(thrust_n: float, moment_nm: tuple[float, float, float] = (0.0, 0.0, 0.0), spray: bool = False,
         hold: bool = False) -> ControlCommand:
    return ControlCommand(thrust_world_n=np.array([0.0, 0.0, thrust_n]), collective_thrust_n=thrust_n,
                          moment_body_nm=np.array(moment_nm), attitude_setpoint_rad=np.zeros(3), spray=spray,
                          hold=hold)


def _airborne(n: int = 1, z: float = 50.0, vehicle: VehicleParams | None = None,
              dist: DisturbanceConfig = CALM, **kw: object) -> FleetSim:
    pos = np.zeros((n, 3))
    pos[:, 0] = 10.0 * np.arange(n)
    pos[:, 2] = z
    return FleetSim(vehicle or VehicleParams(), dist, n, pos, **kw)  # type: ignore[arg-type]


def test_hover_equilibrium_with_thrust_mg() -> None:
    vp = VehicleParams()
    sim = _airborne(3)
    start = sim.state_array()
    hover = _cmd(vp.hover_thrust_n(vp.initial_tank_l))
    for _ in range(1000):  # 10 s
        sim.step([hover] * 3)
    np.testing.assert_allclose(sim.state_array(), start, atol=1e-9)
    assert sim.t_s == pytest.approx(10.0)
    assert sim.step_index == 1000


def test_free_fall_follows_g_t2_over_2_then_stops_on_the_ground() -> None:
    sim = _airborne(1, z=100.0)
    for _ in range(300):  # 3 s
        sim.step([_cmd(0.0)])
    t = sim.t_s
    s = sim.states()[0]
    assert s.position_m[2] == pytest.approx(100.0 - 0.5 * GRAVITY_MPS2 * t * t, abs=1e-9)
    assert s.velocity_mps[2] == pytest.approx(-GRAVITY_MPS2 * t, abs=1e-9)
    for _ in range(500):
        sim.step([_cmd(0.0)])
        assert sim.states()[0].position_m[2] >= 0.0
    s = sim.states()[0]
    assert s.position_m[2] == 0.0
    assert s.landed
    assert sim.contact_speed_mps()[0] == pytest.approx(math.sqrt(2 * GRAVITY_MPS2 * 100.0), rel=1e-3)


def test_energy_and_angular_momentum_conserved_in_a_torque_free_spin() -> None:
    vp = dataclasses.replace(VehicleParams(), inertia_dry_kgm2=(1.5, 2.5, 3.5), tank_volume_l=0.0)
    sim = _airborne(1, z=500.0, vehicle=vp)
    x = sim._x  # set an initial spin and velocity on the live state
    x[0, 3:6] = (3.0, -2.0, 10.0)
    x[0, 9:12] = (1.0, 0.3, 2.0)
    J = vp.inertia_kgm2(0.0)
    m = vp.mass_kg(0.0)

    def energy(s: np.ndarray) -> tuple[float, float, float]:
        w = s[9:12]
        kin_rot = 0.5 * float(w @ (J * w))
        trans = 0.5 * m * float(s[3:6] @ s[3:6]) + m * GRAVITY_MPS2 * s[2]
        return kin_rot, trans, float(np.linalg.norm(J * w))

    e0 = energy(sim.state_array()[0])
    for _ in range(500):  # 5 s, no thrust, no drag
        sim.step([_cmd(0.0)])
    e1 = energy(sim.state_array()[0])
    np.testing.assert_allclose(e1, e0, rtol=1e-8)
    assert not np.allclose(sim.state_array()[0, 9:12], (1.0, 0.3, 2.0))  # the rates did precess


def test_known_rotations() -> None:
    vp = VehicleParams()
    sim = _airborne(2)
    sim._x[0, 11] = 0.5  # yaw rate about body z, level: yaw = 0.5 t
    hover = _cmd(vp.hover_thrust_n(vp.initial_tank_l))
    jx = vp.inertia_kgm2(vp.initial_tank_l)[0]
    roll_cmd = _cmd(vp.hover_thrust_n(vp.initial_tank_l), moment_nm=(2.0, 0.0, 0.0))
    for _ in range(100):  # 1 s
        sim.step([hover, roll_cmd])
    s0, s1 = sim.states()
    assert s0.attitude_rad[2] == pytest.approx(0.5, abs=1e-12)
    assert s0.attitude_rad[:2] == pytest.approx([0.0, 0.0], abs=1e-12)
    assert s1.attitude_rad[0] == pytest.approx(0.5 * (2.0 / jx) * 1.0**2, abs=1e-12)
    assert s1.body_rate_radps[0] == pytest.approx(2.0 / jx, abs=1e-12)


def test_positive_roll_tilts_thrust_toward_minus_y_and_yaw_wraps() -> None:
    b3 = body_z_world(np.array([[0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.1, math.pi / 2]]))
    np.testing.assert_allclose(b3[0], [0.0, -math.sin(0.1), math.cos(0.1)], atol=1e-15)
    np.testing.assert_allclose(b3[1], [math.sin(0.1), 0.0, math.cos(0.1)], atol=1e-15)
    np.testing.assert_allclose(b3[2], [0.0, math.sin(0.1), math.cos(0.1)], atol=1e-15)
    # W(Theta) at level attitude is the identity
    np.testing.assert_allclose(euler_rates(np.zeros((1, 3)), np.array([[0.1, 0.2, 0.3]])), [[0.1, 0.2, 0.3]])
    sim = _airborne(1)
    sim._x[0, 11] = 4.0
    for _ in range(100):
        sim.step([_cmd(VehicleParams().hover_thrust_n(16.0))])
    assert sim.states()[0].attitude_rad[2] == pytest.approx(4.0 - 2 * math.pi, abs=1e-12)


def test_mass_decreases_exactly_with_the_flow_and_inertia_follows() -> None:
    vp = VehicleParams()
    sim = _airborne(2)
    flow_lps = vp.spray_flow_l_per_min / 60.0
    for _ in range(2000):  # 20 s, drone 0 sprays
        sim.step([_cmd(0.0, spray=True), _cmd(vp.hover_thrust_n(16.0))])
    tank = sim.tank_l()
    assert tank[0] == pytest.approx(vp.initial_tank_l - 20.0 * flow_lps, abs=1e-9)
    assert tank[1] == vp.initial_tank_l
    assert sim.mass_kg()[0] == pytest.approx(vp.dry_mass_kg + tank[0] * vp.liquid_density_kg_per_l, abs=1e-9)
    params = PlantParams.from_vehicle(vp)
    jr = dynamics(0.0, sim.state_array(), np.zeros((2, 14)), params)
    assert np.all(np.isfinite(jr))
    assert sim.spraying().tolist() == [True, False]
    for _ in range(math.ceil(100 * tank[0] / flow_lps) + 100):  # empty the tank: it stops at zero
        sim.step([_cmd(0.0, spray=True), _cmd(vp.hover_thrust_n(16.0))])
    assert sim.tank_l()[0] == 0.0
    assert sim.mass_kg()[0] == vp.dry_mass_kg
    assert not sim.spraying()[0]


def test_motor_lag_is_first_order() -> None:
    vp = dataclasses.replace(VehicleParams(), motor_time_constant_s=0.05)
    sim = _airborne(1, vehicle=vp)
    t0 = sim.applied_thrust_n()[0]
    for _ in range(5):  # 0.05 s = one time constant
        sim.step([_cmd(t0 + 100.0)])
    assert sim.applied_thrust_n()[0] == pytest.approx(t0 + 100.0 * (1 - math.exp(-1.0)), abs=1e-6)


def test_commands_saturate_at_the_vehicle_limits() -> None:
    vp = VehicleParams()
    sim = _airborne(1)
    sim.step([_cmd(1e6, moment_nm=(1e6, -1e6, 1e6))])
    assert sim.applied_thrust_n()[0] == vp.max_thrust_n
    np.testing.assert_array_equal(sim.applied_moment_nm()[0], [120.0, -120.0, 30.0])
    sim.step([_cmd(-50.0)])
    assert sim.applied_thrust_n()[0] == vp.min_thrust_n


def test_landed_drone_stays_put_until_thrust_exceeds_weight() -> None:
    vp = VehicleParams()
    sim = FleetSim(vp, DisturbanceConfig(seed=3), 1, [[5.0, -10.0, 0.0]])
    assert sim.landed[0]
    weight = vp.hover_thrust_n(16.0)
    for _ in range(200):  # wind, noise and moments do not move a landed drone below weight
        sim.step([_cmd(0.99 * weight, moment_nm=(50.0, -50.0, 10.0))])
    s = sim.states()[0]
    np.testing.assert_array_equal(s.position_m, [5.0, -10.0, 0.0])
    assert s.landed
    assert np.all(s.velocity_mps == 0.0)
    for _ in range(100):
        sim.step([_cmd(1.2 * weight)])
    assert not sim.landed[0]
    assert sim.states()[0].position_m[2] > 0.5


def test_soft_touchdown_lands() -> None:
    vp = VehicleParams()
    sim = _airborne(1, z=0.3)
    sim._x[0, 5] = -0.5
    for _ in range(200):
        sim.step([_cmd(vp.hover_thrust_n(16.0) * 0.999)])
    assert sim.landed[0]
    assert sim.contact_speed_mps()[0] == 0.0


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000), thrust=st.floats(0.0, 800.0), roll=st.floats(-0.5, 0.5),
       spray=st.booleans())
def test_nothing_goes_through_the_ground_and_the_tank_only_drains(seed: int, thrust: float, roll: float,
                                                                  spray: bool) -> None:
    sim = _airborne(2, z=2.0, dist=DisturbanceConfig(seed=seed))
    sim._x[:, 6] = roll
    tank = sim.tank_l()
    for _ in range(150):
        sim.step([_cmd(thrust, spray=spray), _cmd(0.0, moment_nm=(5.0, 0.0, 0.0), spray=spray)])
        x = sim.state_array()
        assert np.all(x[:, 2] >= 0.0)
        assert np.all(sim.tank_l() <= tank)
        tank = sim.tank_l()


def test_non_finite_command_is_refused_and_nothing_moves() -> None:
    sim = _airborne(2)
    before = sim.state_array()
    with pytest.raises(SimCommandError, match=r"drone\(s\) \[1\]"):
        sim.step([_cmd(300.0), _cmd(float("nan"))])
    np.testing.assert_array_equal(sim.state_array(), before)
    assert sim.step_index == 0
    with pytest.raises(SimCommandError, match="expected 2 commands"):
        sim.step([_cmd(300.0)])
    with pytest.raises(SimCommandError):
        sim.step_array(np.zeros((3, NC)), np.zeros(3, dtype=bool))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"control_rate_hz": 0.0}, "control_rate_hz"),
        ({"integration_rate_hz": -1.0}, "integration_rate_hz"),
        ({"integration_rate_hz": 250.0}, "integer multiple"),
        ({"touchdown_speed_mps": float("nan")}, "touchdown_speed_mps"),
    ],
)
def test_bad_sim_config_is_refused(kwargs: dict[str, float], match: str) -> None:
    with pytest.raises(SimConfigError, match=match):
        SimConfig(**kwargs)


def test_bad_fleet_arguments_are_refused() -> None:
    vp = VehicleParams()
    with pytest.raises(SimConfigError, match="below the ground"):
        FleetSim(vp, CALM, 1, [[0.0, 0.0, -1.0]])
    with pytest.raises(SimConfigError, match="initial_positions_m"):
        FleetSim(vp, CALM, 2, [[0.0, 0.0, 1.0]])
    with pytest.raises(SimConfigError, match="n_drones"):
        FleetSim(vp, CALM, 0, np.zeros((0, 3)))
