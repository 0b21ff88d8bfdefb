"""From the simulation to a real KHR-3HV: KRS export, ICS 3.5 streaming, servo identification.

- `krs`: robot files (joint -> servo ID, direction, trim, limits), degrees <-> KRS units, frames;
- `ics`: the ICS 3.5 position command and reply, and `ServoBus` over a pyserial port;
- `player`: play frames on the robot (ramp, stream, stop safely), or print them (dry run);
- `sysid`: fit the servo model (gain, damping, armature, friction, delay) to a logged response.

Modules are imported by name (`from gaitopt.hardware import krs`): `sysid` needs MuJoCo and
SciPy, the others only numpy and pyserial. The simulated ICS servos the tests drive these modules
with (pyserial `loop://`, or a pseudo-terminal served by a thread) are in tests/simbus.py.
"""
