"""NatNet 3.x packets, the UDP client (unicast and multicast) and frames from marker groups."""

from __future__ import annotations

import ast
import contextlib
import math
import pathlib
import struct
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fabkit.control.hw import mocap, mocap_frames
from fabkit.control.hw.mocap import (
    DEFAULT_MULTICAST_GROUP,
    NAT_FRAMEOFDATA,
    FrameOfData,
    MalformedPacketError,
    NatNetClient,
    UnsupportedVersionError,
    parse_packet,
)
from fabkit.control.hw.mocap_frames import (
    ArmMarkers,
    ConfigurationEstimator,
    arm_to_mocap,
    fit_plate,
    mocap_to_arm,
)
from fabkit.control.hw.natnet_emulator import NatNetEmulator, encode_frame, pcc_source
from fabkit.control.pcc import forward_kinematics
from fabkit.errors import HardwareError, ValidationError

LENGTHS = (0.0378,) * 6
MARKERS = ArmMarkers(LENGTHS)
Q = np.array([0.3, -0.2, 0.5, 0.1, -0.4, 0.2])
TIMEOUT_S = 2.0  # generous: loopback UDP answers in microseconds


def frame_for(q=Q, **kw) -> FrameOfData:
    return NatNetEmulator(MARKERS, **kw).make_frame(forward_kinematics(q, LENGTHS))


# --- the bitstream -----------------------------------------------------------------------------


def test_frame_round_trips_through_the_bitstream():
    frame = frame_for()
    message, parsed = parse_packet(encode_frame(frame))
    assert message == NAT_FRAMEOFDATA
    assert parsed.number == frame.number
    assert list(parsed.marker_sets) == [*MARKERS.names, "all"]
    for name, markers in frame.marker_sets.items():
        np.testing.assert_allclose(parsed.marker_sets[name], markers, atol=1e-6)  # float32
    assert [rb.id for rb in parsed.rigid_bodies] == list(range(1, 8))
    assert all(rb.tracking_valid for rb in parsed.rigid_bodies)
    assert len(parsed.labeled_markers) == 28
    assert parsed.labeled_markers[5].id == (2 << 16) | 2  # model 2, marker 2


def test_hand_built_minimal_frame_parses():
    """An empty frame laid out field by field from the documented 3.x layout."""
    payload = struct.pack("<i", 42) + struct.pack("<i", 0) * 7  # number + 7 empty sections
    payload += struct.pack("<IIdQQQhi", 1, 2, 3.5, 4, 5, 6, 1, 0)
    _, frame = parse_packet(struct.pack("<HH", 7, len(payload)) + payload)
    assert (frame.number, frame.timecode, frame.timestamp, frame.params) == (42, 1, 3.5, 1)
    assert frame.marker_sets == {} and frame.rigid_bodies == ()


@given(
    st.lists(st.integers(0, 6), min_size=0, max_size=5),
    st.integers(0, 2**31 - 1),
    st.floats(-5, 5, width=32),
)
def test_random_frames_round_trip(sizes, number, coord):
    sets = {f"m{i}": np.full((k, 3), coord) for i, k in enumerate(sizes)}
    frame = FrameOfData(number, sets, np.zeros((0, 3)), (), ())
    _, parsed = parse_packet(encode_frame(frame))
    assert parsed.number == number
    assert {k: v.shape for k, v in parsed.marker_sets.items()} == {
        k: v.shape for k, v in sets.items()
    }


VALID = encode_frame(frame_for())


@settings(max_examples=300, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_fuzzed_packets_are_rejected_never_crash(data):
    """Truncations, flipped bytes and random junk parse or raise MalformedPacketError."""
    kind = data.draw(st.sampled_from(["truncate", "flip", "junk", "resize"]))
    if kind == "truncate":
        packet = VALID[: data.draw(st.integers(0, len(VALID) - 1))]
    elif kind == "flip":
        buf = bytearray(VALID)
        for _ in range(data.draw(st.integers(1, 8))):
            buf[data.draw(st.integers(0, len(buf) - 1))] = data.draw(st.integers(0, 255))
        packet = bytes(buf)
    elif kind == "junk":
        packet = data.draw(st.binary(max_size=300))
    else:  # a header that lies about the size
        packet = struct.pack("<HH", 7, data.draw(st.integers(0, 65535))) + VALID[4:]
    with contextlib.suppress(MalformedPacketError):
        parse_packet(packet)


def test_truncated_and_padded_frames_are_malformed():
    with pytest.raises(MalformedPacketError, match="says"):
        parse_packet(VALID[:-1])
    body = VALID[4:] + b"\0"
    with pytest.raises(MalformedPacketError, match="after the end"):
        parse_packet(struct.pack("<HH", 7, len(body)) + body)
    with pytest.raises(MalformedPacketError, match="no header"):
        parse_packet(b"\x07")


def test_client_refuses_other_natnet_versions():
    with pytest.raises(ValidationError, match="natnet_version"):
        NatNetClient(version=(4, 1))
    with (
        NatNetEmulator(MARKERS, natnet_version=(4, 1, 0, 0)) as emu,
        NatNetClient(server=emu.command_address) as client,
        pytest.raises(UnsupportedVersionError, match=r"4\.1\.0\.0.*3\.x"),
    ):
        client.connect(timeout=TIMEOUT_S)


def test_connect_without_a_server_is_a_clear_error():
    with (
        NatNetClient(server=("127.0.0.1", 9)) as client,
        pytest.raises(HardwareError, match="no NatNet server answered"),
    ):
        client.connect(timeout=0.05)


# --- transport -----------------------------------------------------------------------------


def test_unicast_frames_reach_the_client_and_gaps_count_as_lost():
    with (
        NatNetEmulator(MARKERS, loss=0.3, seed=4) as emu,
        NatNetClient(server=emu.command_address) as client,
    ):
        info = client.connect(timeout=TIMEOUT_S)
        assert info.natnet_version[:2] == (3, 0)
        poses = forward_kinematics(Q, LENGTHS)
        got = []
        for _ in range(40):
            if emu.publish(poses):
                frame = client.receive(TIMEOUT_S)
                assert frame is not None
                got.append(frame.number)
        assert got == sorted(got) and len(got) == emu.stats.sent
        # frames dropped between the first and the last received are the gaps seen
        between = got[-1] - got[0] + 1 - len(got)
        assert client.stats.lost == between > 0


def test_multicast_frames_reach_a_client_that_joined_the_group():
    with NatNetClient(multicast=DEFAULT_MULTICAST_GROUP, data_port=0) as client:
        port = client.data_address[1]
        with NatNetEmulator(MARKERS, multicast=DEFAULT_MULTICAST_GROUP, data_port=port) as emu:
            client.server = emu.command_address
            client.connect(timeout=TIMEOUT_S)
            emu.publish(forward_kinematics(Q, LENGTHS))
            frame = client.receive(TIMEOUT_S)
            assert frame is not None and frame.number == 1
            assert client.stats.keepalives == 0  # multicast needs no keep-alive


def test_a_unicast_client_that_stops_its_keep_alives_stops_getting_frames():
    """NAT_KEEPALIVE (10): the emulator drops a subscriber silent for longer than its timeout
    and takes it back on its next keep-alive (the gap shows up as lost frames)."""
    t = [0.0]  # the emulator's clock
    poses = forward_kinematics(Q, LENGTHS)
    with (
        NatNetEmulator(MARKERS, keepalive_timeout_s=3.0, clock=lambda: t[0]) as emu,
        NatNetClient(server=emu.command_address, keepalive_period_s=None) as client,
    ):
        client.connect(timeout=TIMEOUT_S)
        for now in (0.0, 2.9):  # within the timeout of the connect: streamed
            t[0] = now
            emu.publish(poses)
            assert client.receive(TIMEOUT_S) is not None
        t[0] = 3.1
        emu.publish(poses)
        assert client.receive(0.2) is None
        assert emu.stats.expired == 1 and emu.subscribers == []
        client.keep_alive()
        assert _until(lambda: emu.stats.keepalives == 1)
        assert emu.subscribers == [client.address]
        emu.publish(poses)
        frame = client.receive(TIMEOUT_S)
        assert frame is not None and frame.number == 4 and client.stats.lost == 1
        assert client.stats.keepalives == 1


@pytest.mark.parametrize("period", [0.05, None])
def test_periodic_keep_alives_keep_the_stream_alive(period):
    """The client sends keep-alives from receive(); without them the stream stops."""
    with (
        NatNetEmulator(MARKERS, keepalive_timeout_s=0.25) as emu,
        NatNetClient(server=emu.command_address, keepalive_period_s=period) as client,
    ):
        client.connect(timeout=TIMEOUT_S)
        emu.stream(pcc_source(LENGTHS, lambda t: Q), rate_hz=100)
        start = time.monotonic()
        late = 0  # frames received after twice the timeout
        while time.monotonic() - start < 0.8:
            if client.receive(0.02) is not None and time.monotonic() - start > 0.5:
                late += 1
        if period is None:
            assert emu.stats.expired == 1 and late == 0 and client.stats.keepalives == 0
        else:
            assert emu.stats.expired == 0 and late > 10
            assert client.stats.keepalives >= 8 and emu.stats.keepalives >= 8


def test_keep_alive_settings_are_validated():
    with pytest.raises(ValidationError, match="keepalive_period_s"):
        NatNetClient(keepalive_period_s=0.0)
    with pytest.raises(ValidationError, match="keepalive_timeout_s"):
        NatNetEmulator(MARKERS, keepalive_timeout_s=-1.0)


def _until(condition, timeout: float = TIMEOUT_S) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.002)
    return condition()


def test_injected_junk_is_counted_and_the_stream_goes_on():
    with NatNetEmulator(MARKERS) as emu, NatNetClient(server=emu.command_address) as client:
        client.connect(timeout=TIMEOUT_S)
        emu.inject(b"\x07\x00\xff\xff" + bytes(7))
        emu.inject(VALID[:50])
        emu.publish(forward_kinematics(Q, LENGTHS))
        frame = None
        for _ in range(3):
            frame = frame or client.receive(TIMEOUT_S)
        assert frame is not None
        assert client.stats.malformed == 2


def test_streaming_from_a_curvature_trajectory():
    with NatNetEmulator(MARKERS) as emu, NatNetClient(server=emu.command_address) as client:
        client.connect(timeout=TIMEOUT_S)
        emu.stream(pcc_source(LENGTHS, lambda t: Q * min(t, 1.0)), rate_hz=200)
        est = ConfigurationEstimator(MARKERS, now=0.0)
        frames = [client.receive(TIMEOUT_S) for _ in range(5)]
        assert all(f is not None for f in frames)
        e = est.update(frames[-1], 0.0)
        assert e.fresh
        t = frames[-1].number / 200
        np.testing.assert_allclose(e.q, Q * t, atol=1e-5)


# --- frames from markers ---------------------------------------------------------------------


@given(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(-math.pi + 1e-3, math.pi - 1e-3))
def test_plate_fit_recovers_any_pose_exactly(x, y, theta):
    poses = np.array([[x, y, theta]])
    marks = ArmMarkers((0.05,), names=("a", "b"))
    measured = marks.markers_at(np.vstack([poses, poses]))["a"]
    pose, resid = fit_plate(measured, np.asarray(marks.plate))
    np.testing.assert_allclose(pose, [x, y, theta], atol=1e-9)
    assert resid < 1e-9


def test_mocap_axes_are_right_handed_with_y_up():
    xy = np.array([[0.1, 0.2]])
    np.testing.assert_allclose(arm_to_mocap(xy, 0.3), [[0.1, 0.3, -0.2]])
    np.testing.assert_allclose(mocap_to_arm(arm_to_mocap(xy, 0.3)), xy)


def test_estimate_recovers_curvatures_lengths_and_kappa():
    e = ConfigurationEstimator(MARKERS, now=0.0).update(frame_for(), 0.0)
    assert e.fresh and not e.held and e.problem == ""
    np.testing.assert_allclose(e.q, Q, atol=1e-5)
    np.testing.assert_allclose(e.lengths, LENGTHS, rtol=1e-4)
    np.testing.assert_allclose(e.kappa, Q / np.array(LENGTHS), rtol=1e-3)


def test_noise_degrades_the_estimate_gracefully():
    e = ConfigurationEstimator(MARKERS, now=0.0).update(frame_for(noise_m=2e-4, seed=1), 0.0)
    assert e.fresh
    assert np.max(np.abs(e.q - Q)) < 0.05  # 0.2 mm noise on a 24 mm plate: ~0.01-0.02 rad


def test_one_occluded_marker_per_group_still_gives_a_fresh_estimate():
    frame = frame_for()
    for name in MARKERS.names:
        frame.marker_sets[name][1] = 0.0  # reported at the origin: occluded
    e = ConfigurationEstimator(MARKERS, now=0.0).update(frame, 0.0)
    assert e.fresh
    np.testing.assert_allclose(e.q, Q, atol=1e-5)


def test_occlusion_holds_the_last_estimate_then_times_out():
    est = ConfigurationEstimator(MARKERS, now=0.0)
    good = est.update(frame_for(), 0.0)
    bad = frame_for()
    bad.marker_sets["S3"][:2] = np.nan  # two of four markers lost: only two left
    held = est.update(bad, 0.05)
    assert held.held and not held.fresh and not held.timed_out
    assert "S3" in held.problem and "2 of 4" in held.problem
    np.testing.assert_array_equal(held.q, good.q)
    assert held.age_s == pytest.approx(0.05)
    late = est.update(None, 0.05 + MARKERS.hold_timeout_s + 0.01)
    assert late.timed_out and late.held and est.timeouts == 1
    back = est.update(frame_for(), 0.3)
    assert back.fresh and not back.timed_out  # recovers on the next good frame


def test_a_swapped_marker_is_rejected_by_the_fit_residual():
    frame = frame_for()
    frame.marker_sets["S2"][[0, 3]] = frame.marker_sets["S2"][[3, 0]]
    e = ConfigurationEstimator(MARKERS, now=0.0).update(frame, 0.0)
    assert e.held and "residual" in e.problem


def test_a_missing_marker_set_or_a_stretched_segment_is_rejected():
    frame = frame_for()
    del frame.marker_sets["S6"]
    assert "missing" in ConfigurationEstimator(MARKERS, now=0).update(frame, 0).problem
    longer = ArmMarkers(tuple(x * 2 for x in LENGTHS))  # nominal twice the measured length
    assert "nominal" in ConfigurationEstimator(longer, now=0).update(frame_for(), 0).problem


def test_arm_markers_validate():
    with pytest.raises(ValidationError, match=r"mocap\.names"):
        ArmMarkers(LENGTHS, names=("a", "b"))
    with pytest.raises(ValidationError, match=r"mocap\.lengths"):
        ArmMarkers((0.0,))
    with pytest.raises(ValidationError, match=r"mocap\.plate"):
        ArmMarkers(LENGTHS, plate=((0.0, 0.0, 0.0),))


def test_the_frame_estimator_is_still_importable_from_mocap():
    """``mocap`` re-exports what moved to ``mocap_frames`` (the same objects, in __all__)."""
    moved = set(mocap_frames.__all__) - {"MarkerFrame"}
    assert moved <= set(mocap.__all__)
    for name in moved:
        assert getattr(mocap, name) is getattr(mocap_frames, name), name
    imports = {
        node.module.split(".")[0]
        for node in ast.walk(ast.parse(pathlib.Path(mocap_frames.__file__).read_text()))
        if isinstance(node, ast.ImportFrom) and node.level == 1 and node.module
    }
    assert "mocap" not in imports  # mocap_frames stays below mocap: no cycle
