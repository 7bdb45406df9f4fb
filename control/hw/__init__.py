"""Hardware of the thesis rig (3.6.9, 7.2.2.1): drivers, emulators, safety and HIL runs.

- ``jrk``: the Pololu Jrk 21v3/12v12 serial protocol (compact and Pololu), byte transports
  (a stdlib pseudo-terminal transport and an optional pyserial one), the ``Jrk`` driver and the
  per-channel ``Calibration`` from piston placement (0-1000 ticks) to the Jrk target (0-4095).
- ``emulator``: ``JrkEmulator``, Jrk controllers on a real pseudo-terminal with a rate-limited
  actuator model, so every driver is tested against the real byte protocol.
- ``safety``: displacement and rate limits, the loop and measurement watchdog (hold or deflate)
  and the emergency stop that stand between any controller and the actuators.
- ``mocap``: the NatNet 3.x client (unicast with keep-alives, and multicast UDP) and the
  frame-of-data parser.
- ``mocap_frames``: the configuration estimate from groups of four markers (Algorithm 5.1)
  with hold and timeout.
- ``natnet_emulator``: a NatNet server on loopback streaming a simulated arm, with seeded loss.
- ``link``: the versioned binary UDP messages between the two workstations.
- ``sensors``: bend- and force-sensor calibration curves of the hand (3.6.2.3-3.6.2.4).
- ``config``: ``hw.toml`` loading and validation.
- ``rig_setup``: the arm as the rig sees it (segment physics, static gain, safe excursion) and
  the channel limits derived from it (``limits = "auto"``).
- ``arm_plants``: the simulated arms of the emulated rig, the quasi-static plant or the MuJoCo
  chain driven through the actuation map (7.9).
- ``hil_tools``: the rig (emulated or real), the motor station, probe and calibration.
- ``hil``: hardware-in-the-loop runs, emulated or on devices.

No hardware is needed to import or test these modules; pyserial is an optional extra. The
submodules are imported on use (``from fabkit.control.hw.hil import run_hil``).
"""
