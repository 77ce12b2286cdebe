"""The simulator, the plant, the CLI and the written results."""

from __future__ import annotations

import json
import os
import re
import stat

import numpy as np
import pytest

import fdi
from fdi.cli import sim as cli
from fdi.config.experiment import load_config
from fdi.core.series import SERIES
from fdi.figures.paper import FIGURES
from fdi.io.atomic import atomic_write
from fdi.sim import scenarios as sim
from fdi.world.plant import plant_params

from .conftest import CONFIGS, assert_close

REAL = CONFIGS / "reyes_kelly.yaml"
IDEAL = CONFIGS / "reyes_kelly_ideal.yaml"


def test_plant_rk4_converges_with_substeps():
    # one RK4 step per millisecond against 16: the shipped setting is converged
    finals = []
    for sub in (1, 16):
        cfg = load_config(REAL, ["simulation.horizon=1.0", f"plant.substeps={sub}"])
        finals.append(fdi.simulate(cfg, "healthy").series["q"][-1])
    assert_close(finals[0], finals[1], rtol=0.0, atol=1e-7)


def test_semi_implicit_euler_converges_at_first_order_to_rk4():
    # halving the step halves semi-implicit Euler's error against a converged RK4 (first
    # order), and one substep of it is further from the truth than one of RK4
    over = ["simulation.horizon=1.0"]
    truth = fdi.simulate(load_config(REAL, [*over, "plant.substeps=16"]), "healthy")
    err = {}
    for method, sub in (("rk4", 1), ("semi_implicit", 1), ("semi_implicit", 2)):
        cfg = load_config(REAL, [*over, f"plant.substeps={sub}", f"plant.integrator={method}"])
        q = fdi.simulate(cfg, "healthy").series["q"]
        err[method, sub] = float(np.abs(q - truth.series["q"]).max())
    assert 1.7 < err["semi_implicit", 1] / err["semi_implicit", 2] < 2.3
    assert err["semi_implicit", 1] > 100 * err["rk4", 1]


def test_the_integrator_is_checked_and_sets_its_own_substeps():
    with pytest.raises(fdi.ConfigError) as e:
        load_config(REAL, ["plant.integrator=euler"])
    assert str(e.value) == ("plant.integrator: got 'euler', expected one of rk4, semi_implicit")
    from fdi.world.plant import plant_stiffness

    cfg = load_config(CONFIGS / "z1.yaml")
    robot = cfg.robot.build().with_mass_scale(1.05)
    rk4 = plant_stiffness(robot, cfg.plant, cfg.simulation.q0, 1e-3)
    si_cfg = load_config(CONFIGS / "z1.yaml", ["plant.integrator=semi_implicit"])
    si = plant_stiffness(robot, si_cfg.plant, cfg.simulation.q0, 1e-3)
    # the same joint and rate; the bound h lambda < 2 against RK4's 2.785
    assert si.joint == rk4.joint and si.rate == rk4.rate
    assert si.substeps == int(np.ceil(1.2 * si.rate * 1e-3 / 2.0)) > rk4.substeps


def test_the_stiffness_check_predicts_the_substeps_a_plant_needs():
    # Z1's wrist friction is stiff: the check asks for 17 substeps, and the result moves
    # with the step below that (2 substeps) but not above it (docs/arms.md)
    from fdi.world.plant import plant_stiffness

    cfg = load_config(CONFIGS / "z1.yaml", ["simulation.horizon=0.6", "fault.onset=0.3"])
    robot = cfg.robot.build()
    st = plant_stiffness(robot.with_mass_scale(1.05), cfg.plant, cfg.simulation.q0, 1e-3)
    assert st.joint == "joint6" and st.substeps == 17
    runs = {}
    for sub in (2, 17, 34):
        c = load_config(
            CONFIGS / "z1.yaml",
            ["simulation.horizon=0.6", "fault.onset=0.3", f"plant.substeps={sub}"],
        )
        runs[sub] = fdi.simulate(c, "accommodated", robot=robot).series["q"][-1]
    assert np.abs(runs[17] - runs[34]).max() < 1e-5
    assert np.abs(runs[2] - runs[34]).max() > 10 * np.abs(runs[17] - runs[34]).max()


def test_too_few_substeps_warn_in_one_line(caplog):
    cfg = load_config(CONFIGS / "z1.yaml", ["simulation.horizon=0.01", "plant.substeps=2"])
    with caplog.at_level("WARNING", logger="fdi"):
        fdi.simulate(cfg, "healthy")
    [line] = [r.getMessage() for r in caplog.records]
    assert line.startswith("fdi: z1: joint joint6 is stiff") and "it needs 17" in line


def test_coulomb_friction_opposes_motion_with_the_papers_magnitudes():
    cfg = load_config(REAL)
    robot = cfg.robot.build()
    plant = fdi.Plant(robot, plant_params(cfg.plant, robot.damping))
    viscous = robot.damping
    assert_close(
        plant.friction(np.array([1.0, 1.0])) - viscous, [7.170, 1.734], rtol=1e-12, atol=0.0
    )
    assert_close(
        plant.friction(np.array([-1.0, -1.0])) + viscous, [-8.049, -1.734], rtol=1e-12, atol=0.0
    )
    np.testing.assert_array_equal(plant.friction(np.zeros(2)), 0.0)
    ideal = fdi.Plant(robot, plant_params(cfg.plant, robot.damping, ideal=True))
    assert_close(ideal.friction(np.ones(2)), viscous, rtol=1e-15, atol=0.0)


def test_the_hand_is_a_state_dependent_force_on_the_plant():
    # a stiff hand anchored 2 cm away pulls the arm there: at rest, with the controller's
    # own stiffness Kd in series, the end effector settles where the forces balance
    over = [
        "simulation.horizon=2.0",
        "interaction={kind: hand, stiffness: 500.0, damping: 50.0, offset: [0.02, 0.0]}",
    ]
    r = fdi.simulate(load_config(IDEAL, over), "healthy", ideal=True)
    p, p0 = r.series["p"], r.series["p"][0]
    # Kd = 500 N/m against the hand's 500 N/m: the arm goes half way to the anchor
    assert_close(p[-1] - p0, [0.01, 0.0], rtol=0.0, atol=2e-4)


def test_every_output_and_figure_is_written(tmp_path, capsys):
    out = tmp_path / "run"
    rc = cli.main(
        ["--robot", str(REAL), "--out", str(out), "--set", "simulation.horizon=2.5", "--csv"]
    )
    assert rc == 0
    for name in FIGURES:
        assert (out / name).stat().st_size > 10_000, name
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["scenarios"]) == {"healthy", "fault", "accommodated"}
    assert summary["fdi_version"] == fdi.__version__
    fields = set(fdi.Summary.__dataclass_fields__)
    for scenario, s in summary["scenarios"].items():
        assert set(s) == fields, scenario
        data = np.load(out / f"{scenario}.npz")
        assert set(data.files) == {x.name for x in SERIES}
        assert all(len(data[k]) == 2501 for k in data.files)
        lines = (out / f"{scenario}.csv").read_text().splitlines()
        header = lines[0].split(",")
        assert header[:3] == ["t", "q_joint1", "q_joint2"] and "xi_true_y" in header
        # full precision: the CSV reads back to the very same doubles
        table = np.loadtxt(out / f"{scenario}.csv", delimiter=",", skiprows=1)
        np.testing.assert_array_equal(table[:, header.index("w_x")], data["w"][:, 0])
    assert "results in" in capsys.readouterr().out


def test_one_scenario_ideal_reference_engine_and_version(tmp_path, capsys):
    out = tmp_path / "one"
    argv = ["--robot", str(REAL), "--out", str(out), "--scenario", "fault", "--ideal"]
    assert (
        cli.main([*argv, "--no-plots", "--engine", "reference", "--set", "simulation.horizon=0.3"])
        == 0
    )
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["scenarios"]) == ["fault"] and summary["ideal"] is True
    assert summary["scenarios"]["fault"]["engine"] == "reference"
    assert not list(out.glob("*.png")) and not (out / "healthy.npz").exists()
    # the series once, in the .npz, and the log a robot would write (issue 25: the CSV
    # series doubled a UR5 run's 54 MB); --csv adds them as text
    assert summary["files"] == ["fault.log.csv", "fault.npz"]
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        cli._parser().parse_args(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.strip() == f"fdi {fdi.__version__}"
    assert cli.main(["--version"]) == 0


@pytest.mark.parametrize(
    ("argv", "line"),
    [
        (
            ["--set", "observer.gamma=-1.0"],
            "fdi-sim: error: observer.gamma: got -1.0 with smallest eigenvalue -1, expected a "
            "positive-definite matrix",
        ),
        (
            ["--set", "observer.gama=1.0"],
            "fdi-sim: error: observer.gama: unknown key; did you mean 'gamma'?",
        ),
        (
            ["--set", "simulation.dt"],
            "fdi-sim: error: --set: got 'simulation.dt', expected key.path=value",
        ),
        (["--set", "simulation.dt=[1"], "fdi-sim: error: --set simulation.dt: not valid YAML"),
        (["--scenario", "nope"], "fdi-sim: error: argument --scenario: invalid choice: 'nope'"),
        (["--bogus"], "fdi-sim: error: unrecognized arguments: --bogus"),
    ],
)
def test_bad_arguments_exit_2_with_one_clear_line(argv, line, capsys, tmp_path):
    rc = cli.main(["--robot", str(REAL), "--out", str(tmp_path), *argv])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith(line), err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not any(tmp_path.iterdir())


def test_missing_config_exits_2(capsys):
    assert cli.main(["--robot", "no/such.yaml"]) == 2
    assert re.match(r"fdi-sim: error: config file not found", capsys.readouterr().err)


def test_interrupted_run_keeps_what_finished(tmp_path, monkeypatch):
    real_advance = sim.advance_packed
    calls = {"n": 0}

    def interrupting(packed, k_end):
        # the first two calls of a run are the compile trigger and its first chunk; the
        # second run (fault) is interrupted during its second chunk
        calls["n"] += 1
        R = packed.record
        if R.params.faulty and int(R.status[0]) >= sim.CHUNK:
            raise KeyboardInterrupt
        return real_advance(packed, k_end)

    monkeypatch.setattr(sim, "advance_packed", interrupting)
    out = tmp_path / "run"
    rc = cli.main(
        ["--robot", str(REAL), "--out", str(out), "--no-plots", "--set", "simulation.horizon=2.5"]
    )
    assert rc == 130
    # healthy: the compile trigger and two chunks of 2501 samples; fault: the trigger, one
    # chunk, and the call that was interrupted; accommodated: never started
    assert calls["n"] == 6
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenarios"]["healthy"]["completed"] is True
    assert summary["scenarios"]["fault"]["completed"] is False
    assert len(np.load(out / "fault.npz")["t"]) == sim.CHUNK  # the samples before the stop
    assert "accommodated" not in summary["scenarios"]
    assert not list(out.glob(".*"))  # no temporary files left behind


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "x.json"

    def boom(f):
        f.write(b"half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        atomic_write(target, boom)
    assert not target.exists() and not list(tmp_path.iterdir())


@pytest.mark.parametrize("engine", fdi.ENGINES)
def test_divergence_is_a_clear_error(engine):
    cfg = load_config(
        IDEAL, ["simulation.horizon=0.5", "simulation.dt=0.05", "controller.kp=5.0e+6"]
    )
    with pytest.raises(fdi.SimulationError, match=r"healthy: the state .* at t = "):
        fdi.simulate(cfg, "healthy", ideal=True, engine=engine)


def test_unrecorded_runs_keep_the_same_summary():
    cfg = load_config(REAL, ["simulation.horizon=2.5"])
    a = fdi.simulate(cfg, "accommodated")
    b = fdi.simulate(cfg, "accommodated", record=False)
    assert b.series == {}
    da, db = a.summary.to_dict(), b.summary.to_dict()
    for key in ("wall_time_s", "realtime_factor"):
        da.pop(key), db.pop(key)
    assert da == db


def test_atomic_write_gives_a_new_file_the_usual_permissions(tmp_path):
    # a result is a new file like any other: 0666 less the umask, not a temp file's 0600
    mask = os.umask(0o022)
    try:
        path = atomic_write(tmp_path / "r.json", lambda f: f.write(b"{}"))
    finally:
        os.umask(mask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644
    assert path.read_bytes() == b"{}" and [p.name for p in tmp_path.iterdir()] == ["r.json"]


@pytest.mark.parametrize("module", ["sim", "diagnose", "init", "robots", "campaign"])
def test_every_command_says_its_version(module, capsys):
    import importlib

    command = importlib.import_module(f"fdi.cli.{module}")
    capsys.readouterr()
    assert command.main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"fdi {fdi.__version__}"


def test_python_dash_m_fdi_runs_the_commands(capsys):
    import subprocess
    import sys

    from fdi.__main__ import main

    assert main(["--version"]) == 0 and capsys.readouterr().out == f"fdi {fdi.__version__}\n"
    usage = "usage: python -m fdi {sim,diagnose,init,robots,campaign} [ARGS] (each: fdi-COMMAND)"
    assert main(["nope"]) == 2
    assert capsys.readouterr().err == f"{usage}\nfdi: error: unknown command 'nope'\n"
    assert main([]) == 2 and capsys.readouterr().err.endswith("fdi: error: a command is required\n")
    # a command through the interpreter, as a user types it
    done = subprocess.run(
        [sys.executable, "-m", "fdi", "robots", "--version"], capture_output=True, text=True
    )
    assert done.returncode == 0 and done.stdout == f"fdi {fdi.__version__}\n"


@pytest.mark.parametrize("m", [1, 2, 3, 6])
def test_the_console_table_lines_up_for_any_number_of_task_axes(m):
    # the estimate column ends where its title does, with the widest numbers in it
    from types import SimpleNamespace

    s = {
        "detected": True,
        "detection_delay": 1e-3,
        "false_alarms": 0,
        "fault_estimate_final": [-100.0] * m,
        "identification_error_final": 0.5,
        "impedance_error_rms_after_fault": 1e-3,
        "impedance_error_final": 1e-3,
        "realtime_factor": 50.0,
        "diagnosis": "sensor_fault",
        "diagnosis_final": "sensor_fault",
        "contact_link": None,
    }
    row = cli._row(SimpleNamespace(name="fault", summary=SimpleNamespace(to_dict=lambda: s)), m)
    title = cli.header(m)
    assert row.index("]") + 1 == title.index("w final [N]") + len("w final [N]")
    for name, value in (("id.err[N]", "0.50"), ("RTF", "50.0")):
        assert row.index(value) + len(value) == title.index(name) + len(name), name
