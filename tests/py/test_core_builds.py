"""The two builds of firmware/core through ctypes, and the parameter files.

- fixed vs double agreement over a one-hour session (issue 2 §7, targets
  0.05 degC liner and 0.5 mbar pressure), and over ten minutes with every
  effect on and off, with and without the IMU: all seven outputs, limits
  about 3x the measured difference, each far below what a stuck model misses;
- car/parameter files: a missing, mistyped or ill-typed key is one clear
  error naming file, line and field; paramgen exits non-zero and keeps its
  output file;
- the parameter table the firmware links is the quantised reference set.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wheeltherm.core import CORNERS, Model, library
from wheeltherm.errors import WheelthermError
from wheeltherm.params import load_phys, schema
from gen_module import gen_session as _gen_module

ROOT = Path(__file__).resolve().parents[2]
CAR = ROOT / "data" / "car.toml"
PARAMS = ROOT / "data" / "params.toml"


@pytest.fixture(scope="module")
def hour_session():
    gen = _gen_module()
    session, _ = gen.generate(3600.0, 7, [100.0, 67.0, 33.0, 0.0], [], CAR, ROOT / "data" / "truth_params.toml")
    return session


# Largest |fixed - double| measured over all four corners (values in CSV
# units: degC, bar); the limits are about 3x these.
OUTPUTS = ("TLinerPred", "pTyrePred", "TGasPred", "TDiscPred", "TRimPred", "TBulkPred", "TSurfPred")
# one hour, default effects, IMU: measured 0.0057, 1.65e-5, 0.0019, 0.025, 0.0079, 0.0076, 0.0071
HOUR_LIMITS = dict(zip(OUTPUTS, (0.017, 5e-5, 6e-3, 0.08, 0.024, 0.023, 0.021)))
# ten minutes, every effect configuration below, worst of them:
# with the IMU  0.0039, 2.8e-5, 0.0038, 0.023, 0.0031, 0.0055, 0.0083
# without it    0.017, 1.1e-4, 0.012, 0.023, 0.0030, 0.024, 0.046 (the
#   estimator holds a_y within 3 g: before, the wheel-speed yaw under braking
#   read 31 m/s^2 and Fy saturated in the fixed build only, 1.8 degC at the liner)
# pad_mu_temperature on: TDiscPred 0.092 (mu ratio quantised per tick), TRimPred 0.014
LIMITS = {
    "imu": dict(zip(OUTPUTS, (0.012, 9e-5, 0.012, 0.07, 0.045, 0.017, 0.025))),
    "no_imu": dict(zip(OUTPUTS, (0.055, 3.3e-4, 0.037, 0.07, 0.045, 0.072, 0.14))),
}
PAD_MU_DISC_LIMIT = 0.28


def limit(config: str, imu: str, out: str) -> float:
    if out == "TDiscPred" and config in ("pad_mu_temperature_on", "all_on"):
        return PAD_MU_DISC_LIMIT
    return LIMITS[imu][out]


def max_diff(fix: dict, ref: dict, out: str) -> float:
    return max(float(np.nanmax(np.abs(fix[f"{out}{c}"] - ref[f"{out}{c}"]))) for c in CORNERS)


def stuck_diff(ref: dict, out: str) -> float:
    """What a model that never moves from its first prediction would score."""
    worst = []
    for c in CORNERS:
        v = ref[f"{out}{c}"]
        first = v[~np.isnan(v)][0]
        worst.append(float(np.nanmax(np.abs(v - first))))
    return min(worst)


def test_fixed_matches_double_over_one_hour(hour_session):
    phys = load_phys(CAR, PARAMS)
    ref = Model(phys, "ref").run(hour_session)
    fix = Model(phys, "fix").run(hour_session)
    assert hour_session["time"][-1] - hour_session["time"][0] >= 3599.0
    for c in CORNERS:
        live = ~np.isnan(ref[f"TLinerPred{c}"])
        assert live.mean() > 0.99
    for out in OUTPUTS:
        d = max_diff(fix, ref, out)
        assert d <= HOUR_LIMITS[out], (out, d)
        # a fixed build stuck at its start would fail by far
        assert stuck_diff(ref, out) > 100 * HOUR_LIMITS[out], out
    # issue 2's targets: 0.05 degC liner, 0.5 mbar
    assert max_diff(fix, ref, "TLinerPred") <= 0.05
    assert 1000.0 * max_diff(fix, ref, "pTyrePred") <= 0.5


@pytest.fixture(scope="module")
def ten_minutes(hour_session):
    with_imu = {k: hour_session[k][:60000] for k in hour_session.names}
    # without the IMU the estimator takes accelerations and yaw from the wheels
    no_imu = {k: v for k, v in with_imu.items() if k not in ("aLong", "aLat", "yawRate")}
    return {"imu": with_imu, "no_imu": no_imu}


def effect_configs() -> dict[str, dict[str, bool]]:
    names = library("ref").effect_names
    default = load_phys(CAR, PARAMS).effects()
    configs = {"default": {}, "all_on": {f"effects.{e}": True for e in names},
               "all_off": {f"effects.{e}": False for e in names}}
    for e in names:
        configs[f"{e}_{'off' if default[e] else 'on'}"] = {f"effects.{e}": not default[e]}
    return configs


@pytest.mark.parametrize("imu", ["imu", "no_imu"])
@pytest.mark.parametrize("config", list(effect_configs()))
def test_fixed_matches_double_every_effect(ten_minutes, config, imu):
    """All seven outputs, each effect switched from its default, all on, all
    off; with and without the IMU."""
    session = ten_minutes[imu]
    phys = load_phys(CAR, PARAMS, effect_configs()[config])
    ref = Model(phys, "ref").run(session)
    fix = Model(phys, "fix").run(session)
    assert (fix["aLatVehicle"] != 0).any()
    for out in OUTPUTS:
        d = max_diff(fix, ref, out)
        assert d <= limit(config, imu, out), (config, imu, out, d)
        # the limit is far below how much the output moves whenever it moves
        # (all effects off leaves the tyre nodes flat: nothing to fall short of)
        moved = stuck_diff(ref, out)
        assert moved > 3 * limit(config, imu, out) or (config == "all_off" and out != "TDiscPred"), (config, out, moved)


def test_effects_switch_terms(hour_session):
    """Switching an effect off changes what it should and only that."""
    short = {k: hour_session[k][:60000] for k in hour_session.names}
    base = Model(load_phys(CAR, PARAMS), "ref").run(short)
    no_sel = Model(load_phys(CAR, PARAMS, {"effects.strain_energy_loss": False}), "ref").run(short)
    assert np.nanmax(no_sel["qSELRL"]) == 0.0 and np.nanmax(base["qSELRL"]) > 100.0
    assert np.nanmean(no_sel["TBulkPredRL"]) < np.nanmean(base["TBulkPredRL"]) - 1.0
    exh = Model(load_phys(CAR, PARAMS, {"effects.exhaust_heating": True}), "ref").run(short)
    assert np.nanmean(exh["TSurfPredRL"]) > np.nanmean(base["TSurfPredRL"]) + 0.1
    np.testing.assert_allclose(exh["TSurfPredFL"], base["TSurfPredFL"], equal_nan=True)


def write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def car_text(drop: str | None = None, replace: tuple[str, str] | None = None) -> str:
    text = CAR.read_text()
    if drop:
        text = "\n".join(line for line in text.splitlines() if not line.startswith(drop))
    if replace:
        text = text.replace(*replace)
    return text


def test_car_missing_key(tmp_path):
    car = write(tmp_path, "car.toml", car_text(drop="disc_mass_kg"))
    with pytest.raises(WheelthermError) as e:
        load_phys(car)
    assert e.value.path == str(car) and e.value.field in ("brake.front.disc_mass_kg", "brake.rear.disc_mass_kg")
    assert "missing" in e.value.message
    assert e.value.line is not None  # the section it belongs to


def test_car_mistyped_key(tmp_path):
    car = write(tmp_path, "car.toml", car_text(replace=("wheelbase_m", "wheelbase_mm")))
    with pytest.raises(WheelthermError) as e:
        load_phys(car)
    lines = car.read_text().splitlines()
    assert e.value.field == "vehicle.wheelbase_mm" and "did you mean wheelbase_m" in e.value.message
    assert lines[e.value.line - 1].startswith("wheelbase_mm")


def test_car_wrong_type_and_bad_value(tmp_path):
    car = write(tmp_path, "car.toml", car_text(replace=("mass_kg = 1250.0", 'mass_kg = "heavy"')))
    with pytest.raises(WheelthermError) as e:
        load_phys(car)
    assert e.value.field == "vehicle.mass_kg" and e.value.line is not None and "number" in e.value.message
    neg = write(tmp_path, "neg.toml", car_text(replace=("mass_kg = 1250.0", "mass_kg = -1.0")))
    with pytest.raises(WheelthermError) as e:
        load_phys(neg).compile()
    assert e.value.field == "vehicle.mass_kg" and "> 0" in e.value.message


def test_brake_check_names_its_section(tmp_path):
    car = write(tmp_path, "car.toml", car_text(replace=("piston_area_cm2 = 17.62", "piston_area_cm2 = -1.0")))
    with pytest.raises(WheelthermError) as e:
        load_phys(car).compile()
    assert e.value.field == "brake.rear.piston_area_cm2" and e.value.message == "must be > 0"
    assert e.value.path == str(car)


def test_params_unknown_section_and_table_shape(tmp_path):
    bad = write(tmp_path, "p.toml", "[tyres]\nh_in_w_m2k = 20\n")
    with pytest.raises(WheelthermError) as e:
        load_phys(CAR, bad)
    assert e.value.line == 1 and "did you mean [tyre]" in e.value.message
    short = write(tmp_path, "q.toml", "[brake.front]\nkconv_w_m2k = [[1.0, 2.0]]\n")
    with pytest.raises(WheelthermError) as e:
        load_phys(CAR, short)
    assert e.value.line == 2 and "expected 40" in e.value.message


def test_paramgen_bad_input_keeps_output(tmp_path):
    out = tmp_path / "table.c"
    out.write_text("previous\n")
    car = write(tmp_path, "car.toml", car_text(drop="pad_mu"))
    r = subprocess.run([sys.executable, str(ROOT / "tools" / "paramgen.py"), "--car", str(car),
                        "--params", str(PARAMS), "-o", str(out)], capture_output=True, text=True)
    assert r.returncode == 2
    assert f"{car}:" in r.stderr and "pad_mu" in r.stderr
    assert out.read_text() == "previous\n"


def test_firmware_table_is_quantised_reference():
    """build/gen/wt_params_table.c holds round(value * 2^Q) of the compiled set."""
    text = (ROOT / "build" / "gen" / "wt_params_table.c").read_text()
    fixed_part = text.split("#else", 1)[1]
    compiled = np.frombuffer(load_phys(CAR, PARAMS).compile(), dtype=np.float64)
    for f in library("ref").param_fields:
        if f.name not in ("gain_gas", "g_liner_gas0", "brake_torque_per_bar"):
            continue
        line = next(line for line in fixed_part.splitlines() if line.strip().startswith(f".{f.name} ="))
        ints = [int(x.rstrip("uLL")) for x in line.split("{")[1].split("}")[0].split(",")]
        q = 40 if f.name.startswith("gain") else 16
        want = np.rint(compiled[f.offset // 8: f.offset // 8 + f.count] * 2.0**q).astype(np.int64)
        assert ints == list(want)


def test_schema_matches_car_contract():
    """The keys issue 2 names for the car file are required by the schema."""
    required = {f.name for f in schema().values() if f.flags & 1}
    for key in ("vehicle.mass_kg", "vehicle.wheelbase_m", "vehicle.cg_height_m", "vehicle.track_m",
                "vehicle.front_mass_fraction", "vehicle.tyre_radius_m", "tyre.cavity_volume_l",
                "tyre.cold_pressure_bar", "brake.front.piston_area_cm2", "brake.rear.effective_radius_mm",
                "brake.front.pad_mu", "brake.rear.disc_mass_kg"):
        assert key in required
