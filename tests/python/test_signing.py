"""Signed messages in Python (copulacov.signing, docs/security.md): keys are private, genuine envelopes open to
their payload, and every forgery is refused by kind."""

from __future__ import annotations

import os
import stat

import pytest

from copulacov.signing import REPLAY_WINDOW, Refused, Signer, Verifier, load_key, load_team, make_team

PAYLOAD = bytes(range(40))


@pytest.fixture
def team(tmp_path):
    team_file, keys = make_team(3, tmp_path / "lab")
    return load_team(team_file), keys


def test_a_folder_holding_a_team_keeps_its_private_keys(run_cli, tmp_path):
    team_file, keys = make_team(2, tmp_path / "lab")
    before = {p: p.read_bytes() for p in [team_file, *keys.values()]}
    with pytest.raises(FileExistsError, match="already holds a team"):
        make_team(3, tmp_path / "lab")
    proc = run_cli("keys", "--robots", "3", "--out", tmp_path / "lab")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert f"--out {tmp_path / 'lab'}: already holds a team" in proc.stderr
    assert {p: p.read_bytes() for p in before} == before


def test_keys_are_private_and_a_key_readable_by_others_is_refused(tmp_path):
    team_file, keys = make_team(2, tmp_path / "lab", bridge=True)
    assert sorted(keys) == ["bridge", "launcher", "mocap", "robot0", "robot1"]
    assert stat.S_IMODE((tmp_path / "lab" / "keys").stat().st_mode) == 0o700
    for path in keys.values():
        assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert "secret" not in team_file.read_text()
    os.chmod(keys["robot0"], 0o640)
    with pytest.raises(ValueError, match="chmod 600"):
        load_key(keys["robot0"])


def test_a_genuine_envelope_opens_and_forgeries_are_refused_by_kind(team, tmp_path):
    t, keys = team
    robot0 = Signer(t, load_key(keys["robot0"]))
    mocap = Signer(t, load_key(keys["mocap"]))
    v = Verifier(t)
    payload, sender = v.open("COPULACOV_CMD_0", robot0.wrap("COPULACOV_CMD_0", PAYLOAD))
    assert payload == PAYLOAD and sender.name == "robot0"

    def refused(channel, data):
        with pytest.raises(Refused) as e:
            v.open(channel, data)
        return e.value.kind

    assert refused("COPULACOV_CMD_0", PAYLOAD) == "unsigned"
    flipped = bytearray(robot0.wrap("COPULACOV_CMD_0", PAYLOAD))
    flipped[-64 - 32 - 2 - 1] ^= 1  # the payload's last byte
    assert refused("COPULACOV_CMD_0", bytes(flipped)) == "bad signature"
    stranger_team, stranger_keys = make_team(3, tmp_path / "strangers")
    stranger = Signer(load_team(stranger_team), load_key(stranger_keys["robot0"]))
    assert refused("COPULACOV_CMD_0", stranger.wrap("COPULACOV_CMD_0", PAYLOAD)) == "bad signature"
    assert refused("COPULACOV_CMD_1", robot0.wrap("COPULACOV_CMD_1", PAYLOAD)) == "wrong role for the channel"
    assert refused("COPULACOV_MOCAP", robot0.wrap("COPULACOV_MOCAP", PAYLOAD)) == "wrong role for the channel"
    assert refused("COPULACOV_CMD_0", robot0.wrap("COPULACOV_STATUS_0", PAYLOAD)) == "wrong role for the channel"
    genuine = mocap.wrap("COPULACOV_MOCAP", PAYLOAD)
    v.open("COPULACOV_MOCAP", genuine)
    assert refused("COPULACOV_MOCAP", genuine) == "replay"
    assert v.refused == {
        "unsigned": 1,
        "bad signature": 2,
        "unknown sender": 0,
        "wrong role for the channel": 3,
        "replay": 1,
        "stale epoch": 0,
    }


def test_reordering_within_the_window_and_a_restart(team):
    t, keys = team
    v = Verifier(t)
    first = Signer(t, load_key(keys["robot2"]))
    sent = [first.wrap("COPULACOV_MAP", PAYLOAD) for _ in range(REPLAY_WINDOW + 10)]
    v.open("COPULACOV_MAP", sent[-1])
    accepted = 0
    for data in sent[:-1]:
        try:
            v.open("COPULACOV_MAP", data)
            accepted += 1
        except Refused as e:
            assert e.kind == "replay"
    assert accepted == REPLAY_WINDOW - 1
    import time

    time.sleep(0.002)
    restarted = Signer(t, load_key(keys["robot2"]))  # a new process: a newer epoch
    v.open("COPULACOV_MAP", restarted.wrap("COPULACOV_MAP", PAYLOAD))
    with pytest.raises(Refused, match="stale epoch"):
        v.open("COPULACOV_MAP", sent[3])


def test_one_signature_covers_a_batch_and_the_envelope_is_its_lcm_type(team):
    from copulacov_msgs import signed_envelope_t

    t, keys = team
    robot1 = Signer(t, load_key(keys["robot1"]))
    v = Verifier(t)
    command, status = robot1.wrap_batch([("COPULACOV_CMD_1", PAYLOAD), ("COPULACOV_STATUS_1", PAYLOAD[:5])])
    assert command[-64:] == status[-64:]  # one signature
    for index, (data, channel, payload) in enumerate(
        [(command, "COPULACOV_CMD_1", PAYLOAD), (status, "COPULACOV_STATUS_1", PAYLOAD[:5])]
    ):
        e = signed_envelope_t.decode(data)
        assert (e.sender, e.channel, e.payload, e.batch_size, e.batch_index) == (1, channel, payload, 2, index)
        assert e.encode() == data
    with pytest.raises(Refused, match="wrong role"):
        v.open("COPULACOV_CMD_1", status)  # moved to its sibling's channel
    changed = bytearray(status)
    changed[-64 - 64] ^= 1  # the command's digest
    with pytest.raises(Refused, match="bad signature"):
        v.open("COPULACOV_STATUS_1", bytes(changed))
    assert v.open("COPULACOV_CMD_1", command)[0] == PAYLOAD
    assert v.open("COPULACOV_STATUS_1", status)[0] == PAYLOAD[:5]
    with pytest.raises(ValueError, match="a batch of 1 to 8"):
        robot1.wrap_batch([])


def test_a_mocap_source_signs_frames_as_the_motion_capture_role(team):
    from copulacov_msgs import mocap_poses_t

    from copulacov.signing import MocapSource

    t, keys = team
    with pytest.raises(ValueError, match="role robot, not mocap"):
        MocapSource(t, load_key(keys["robot0"]), robots=3)
    source = MocapSource(t, load_key(keys["mocap"]), robots=3, lcm_url="memq://")
    got = []
    source.lcm.subscribe("COPULACOV_MOCAP", lambda channel, data: got.append(data))
    source.publish({0: (1.0, 2.0, 0.5), 2: (3.0, 4.0, 6.0)}, utime=123)
    source.publish({1: (0.5, 0.5, 0.0)})
    for _ in range(2):
        source.lcm.handle_timeout(100)
    v = Verifier(t)
    first, second = (mocap_poses_t.decode(v.open("COPULACOV_MOCAP", data)[0]) for data in got)
    assert (first.utime, first.step, second.step) == (123, 0, 1)
    assert list(first.tracked) == [1, 0, 1] and list(second.tracked) == [0, 1, 0]
    assert (first.x_m[2], first.y_m[2], first.theta_rad[2]) == (3.0, 4.0, 6.0)
    for bad, match in (({3: (0.0, 0.0, 0.0)}, "robot id 3"), ({0: (float("nan"), 0.0, 0.0)}, "finite")):
        with pytest.raises(ValueError, match=match):
            source.publish(bad)
