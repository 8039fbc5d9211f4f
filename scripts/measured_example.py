"""Generate a lab-like measured test set with known answers (a simulated rig, 60 s at 1 kHz).

    python scripts/measured_example.py OUT_DIR

The rig is rths's servo-hydraulic plant with a heavier piston and a damper current the default
plant does not have (m = 100 kg, i = 0.5 A), sensor noise (2 um on the displacement, 2 N on the
force), run at 1000 Hz (3 RK4 sub-steps). Written, with a DAQ header block, in mm and kN:

* closed_loop.csv: the proposed controller (Table 4's G0,2) tracking a 0.1-10 Hz, 5 mm, 60 s
  chirp: Time, Target, Command, Measured, Force (for `rths evaluate`, `rths replay`);
* open_loop.csv: the same chirp as an open-loop command, held over each sample: Time, Command,
  Measured (for `rths identify`, `rths replay`);
* mr_*.csv: displacement-force tests of the default damper at 0, 2 and 5 A, sinusoids of 3, 5
  and 10 mm at 1, 2 and 5 Hz (for `rths fit-damper`), and the configs ident.yaml and damper.yaml.
"""

import sys
from pathlib import Path

import numpy as np

from rths.controllers import ProposedController
from rths.measured.validation import replay
from rths.plant import ActuatorParams, DamperParams, PlantParams, SensorNoise
from rths.signals import ChirpSignal
from rths.simulate import simulate_tracking

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from measured_files import damper_rig, write_text  # noqa: E402 - tests/ is on sys.path from the line above

FS = 1000.0
SUBSTEPS = 3
RIG = PlantParams(actuator=ActuatorParams(m=100.0), damper=DamperParams(i=0.5),
                  sensor_noise=SensorNoise(displacement_rms_m=2e-6, force_rms_n=2.0, seed=11))


def main(out):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    chirp = ChirpSignal(type="chirp", f0_hz=0.1, f1_hz=10.0, amplitude_m=0.005, duration_s=60.0, ramp_s=0.5)
    d = chirp.generate(FS)
    t = np.arange(len(d)) / FS
    res = simulate_tracking(d, FS, ProposedController(type="proposed"), RIG, SUBSTEPS)
    write_text(out / "closed_loop.csv", {"Time [s]": t, "Target [mm]": 1e3 * res.d, "Command [mm]": 1e3 * res.dc,
                                         "Measured [mm]": 1e3 * res.dm, "Force [kN]": 1e-3 * res.force}, fs=FS)
    ol = replay(RIG, d, FS, SUBSTEPS)  # noise-free response to the held command
    noise = RIG.sensor_noise.draw(len(d))[0]
    write_text(out / "open_loop.csv", {"Time [s]": t, "Command [mm]": 1e3 * d, "Measured [mm]": 1e3 * (ol.dm + noise)},
               fs=FS)
    tests = damper_rig(out, currents=(0.0, 2.0, 5.0), cases=((0.003, 5.0), (0.005, 1.0), (0.01, 2.0)))
    (out / "ident.yaml").write_text(
        "study: ident_measured\nkind: identify\nsample_rate_hz: 1000\n"
        "identification:\n  orders: [1, 2, 3, 4]\n  data: {path: open_loop.csv}\n")
    lines = ["study: damper_measured", "velocity: savgol", "tests:"]
    lines += [f"  - {{path: {Path(x['path']).name}, current_a: {x['current_a']:g}}}" for x in tests]
    (out / "damper.yaml").write_text("\n".join(lines) + "\n")
    print(f"wrote {out}: closed_loop.csv, open_loop.csv, {len(tests)} damper tests, ident.yaml, damper.yaml")


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", nargs="?", default="measured_example", help="folder to write (default: measured_example)")
    main(ap.parse_args().out)
