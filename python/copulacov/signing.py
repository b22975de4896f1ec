"""Signed messages in Python (docs/security.md): the same envelopes, team files and key files as the nodes'
(cpp/nodes/signing.hpp), with PyNaCl (libsodium's Ed25519).

The launcher uses it to make a run's keys and to sign what it publishes; replay and the viewer verify logs and
live traffic with it. A lab's own motion-capture client (VRPN, NatNet, …) publishes its poses to the robots as
the motion-capture role with MocapSource, once per frame of the tracker::

    from copulacov.signing import MocapSource

    source = MocapSource("team.toml", "keys/mocap.key", robots=3)  # the key of the team's "mocap" sender
    while True:
        bodies = client.poll()                 # the client's rigid bodies, in the scenario's frame
        source.publish({k: (b.x, b.y, b.yaw) for k, b in bodies.items()})  # untracked robots: leave them out

Signer.publish signs any other message.
"""

from __future__ import annotations

import base64
import functools
import hashlib
import math
import os
import stat
import struct
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from copulacov.scenario import toml_module

__all__ = [
    "REFUSALS",
    "ROLES",
    "MocapSource",
    "Refused",
    "Sender",
    "Signer",
    "Team",
    "Verifier",
    "load_key",
    "load_team",
    "is_envelope",
    "make_team",
    "may_publish",
]

ROLES = ("robot", "mocap", "bridge", "launcher")  # in the order of signed_envelope_t.role
REFUSALS = ("unsigned", "bad signature", "unknown sender", "wrong role for the channel", "replay", "stale epoch")
REPLAY_WINDOW = 256
MAX_BATCH = 8  # messages one signature may cover
SIGNED_TAG = b"copulacov-envelope-v2"  # what a signature covers starts with this, then the batch's digests


@functools.cache
def _envelope_hash() -> bytes:
    from copulacov_msgs import signed_envelope_t

    fingerprint: bytes = signed_envelope_t._get_packed_fingerprint()  # lcm-gen's classes are untyped
    return fingerprint


class Refused(ValueError):
    """An envelope refused; ``kind`` is one of REFUSALS."""

    def __init__(self, kind: str):
        super().__init__(kind)
        self.kind = kind


@dataclass(frozen=True)
class Sender:
    id: int
    name: str
    role: str
    public_key: bytes
    robot: int = -1


@dataclass
class Team:
    senders: list[Sender] = field(default_factory=list)

    def find(self, sender_id: int) -> Sender | None:
        return next((s for s in self.senders if s.id == sender_id), None)

    def to_toml(self) -> str:
        lines = []
        for s in self.senders:
            lines += ["[[senders]]", f"id = {s.id}", f'name = "{s.name}"', f'role = "{s.role}"']
            if s.role == "robot":
                lines.append(f"robot = {s.robot}")
            lines += [f'public_key = "{base64.b64encode(s.public_key).decode()}"', ""]
        return "\n".join(lines)


def load_team(path: str | os.PathLike[str]) -> Team:
    """Reads a team file; raises ValueError (one line naming the file and key) when it is malformed."""
    path = Path(path)
    try:
        data = toml_module().loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise ValueError(f"{path}: cannot read the team file ({e})") from None
    team = Team()
    for k, s in enumerate(data.get("senders", [])):
        where = f"{path}: senders[{k}]"
        try:
            key = base64.b64decode(s["public_key"], validate=True)
            sender = Sender(int(s["id"]), str(s["name"]), str(s["role"]), key, int(s.get("robot", -1)))
        except (KeyError, TypeError, ValueError):
            raise ValueError(f"{where}: expected id, name, role and public_key (base64)") from None
        if sender.role not in ROLES or len(key) != 32 or (sender.role == "robot" and sender.robot < 0):
            raise ValueError(f"{where}: a role of {', '.join(ROLES)}, a 32-byte key, and robot for a robot")
        if team.find(sender.id):
            raise ValueError(f"{where}: id {sender.id} is listed twice")
        team.senders.append(sender)
    if not team.senders:
        raise ValueError(f"{path}: the team file lists no [[senders]]")
    return team


def load_key(path: str | os.PathLike[str]) -> tuple[int, bytes]:
    """A private key file: (sender id, libsodium's 64-byte secret key). Refused when others may read it."""
    path = Path(path)
    try:
        info = path.stat()
        if info.st_mode & 0o077:
            raise ValueError(f"{path}: a private key readable by others is refused (chmod 600 {path})")
        data = toml_module().loads(path.read_text(encoding="utf-8"))
    except OSError as e:
        raise ValueError(f"{path}: cannot read the key file ({e.strerror or e})") from None
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a key file (not text)") from None
    except toml_module().TOMLDecodeError as e:
        raise ValueError(f"{path}: not a key file ({e})") from None
    try:
        secret = base64.b64decode(data["secret_key"], validate=True)
        sender = data["sender"]
    except (KeyError, TypeError, ValueError):
        raise ValueError(f"{path}: expected sender (an integer) and secret_key (base64)") from None
    if len(secret) != 64 or not isinstance(sender, int) or isinstance(sender, bool):
        raise ValueError(f"{path}: expected sender (an integer) and secret_key (64 bytes in base64)")
    return sender, secret


def _write_private(path: Path, text: str) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        os.fchmod(f.fileno(), 0o600)
        f.write(text)


def make_team(robots: int, folder: str | os.PathLike[str], *, bridge: bool = False) -> tuple[Path, dict[str, Path]]:
    """Fresh keys for a team of ``robots`` robot controllers, a motion-capture source, a launcher (and a ROS
    bridge): ``folder/team.toml`` (public keys) and ``folder/keys/<name>.key`` (each 0600, in a 0700 folder).
    Returns the team file and the key file of each sender by name (``robot0``, …, ``mocap``, ``launcher``).
    Raises FileExistsError if ``folder`` already holds a team: its private keys are never replaced."""
    from nacl.signing import SigningKey

    folder = Path(folder)
    keys_dir = folder / "keys"
    if (folder / "team.toml").exists() or keys_dir.exists():
        raise FileExistsError(f"{folder}: already holds a team (team.toml or keys/); choose another folder")
    keys_dir.mkdir(parents=True, exist_ok=True)
    os.chmod(keys_dir, stat.S_IRWXU)
    names = [(f"robot{k}", "robot", k) for k in range(robots)] + [("mocap", "mocap", -1), ("launcher", "launcher", -1)]
    if bridge:
        names.append(("bridge", "bridge", -1))
    team = Team()
    files: dict[str, Path] = {}
    for sender_id, (name, role, robot) in enumerate(names):
        key = SigningKey.generate()
        public = bytes(key.verify_key)
        team.senders.append(Sender(sender_id, name, role, public, robot))
        files[name] = keys_dir / f"{name}.key"
        secret = base64.b64encode(bytes(key) + public).decode()
        _write_private(files[name], f'sender = {sender_id}\nsecret_key = "{secret}"\n')
    team_file = folder / "team.toml"
    team_file.write_text(team.to_toml(), encoding="utf-8")
    return team_file, files


def may_publish(sender: Sender, channel: str) -> bool:
    """As cpp/nodes/signing.cc: who may publish on which channel."""
    if channel in ("COPULACOV_MOCAP", "COPULACOV_TRUTH"):
        return sender.role in ("mocap", "bridge")
    if channel == "COPULACOV_SCENARIO":
        return sender.role == "launcher"
    if sender.role != "robot":
        return False
    if channel == "COPULACOV_MAP":
        return True
    for prefix in ("COPULACOV_CMD_", "COPULACOV_STATUS_"):
        if channel.startswith(prefix):
            return channel[len(prefix) :] == str(sender.robot)
    return False


def is_envelope(data: bytes) -> bool:
    """Whether ``data`` is an encoded signed_envelope_t (by its type fingerprint)."""
    return data[:8] == _envelope_hash()


class Signer:
    """Signs envelopes as one sender of a team (a new epoch per Signer: a restarted process is newer)."""

    def __init__(self, team: Team, key: tuple[int, bytes]):
        from nacl.signing import SigningKey

        sender_id, secret = key
        sender = team.find(sender_id)
        self._key = SigningKey(secret[:32])
        if sender is None or bytes(self._key.verify_key) != sender.public_key:
            raise ValueError(f"key of sender {sender_id}: not the team file's public key for it")
        self.sender = sender
        self.epoch = time.time_ns() // 1000
        self.sequence = 0

    def wrap(self, channel: str, payload: bytes) -> bytes:
        """The signed envelope carrying ``payload`` (an encoded message) on ``channel``."""
        return self.wrap_batch([(channel, payload)])[0]

    def wrap_batch(self, batch: list[tuple[str, bytes]]) -> list[bytes]:
        """Envelopes of up to MAX_BATCH messages (channel, encoded payload) under one signature, in order."""
        if not 1 <= len(batch) <= MAX_BATCH:
            raise ValueError(f"a batch of 1 to {MAX_BATCH} messages")
        heads = []
        for index, (channel, payload) in enumerate(batch):
            self.sequence += 1
            type_hash = payload[:8].rjust(8, b"\0")  # the payload's type fingerprint
            name = channel.encode() + b"\0"
            heads.append(
                _envelope_hash()
                + struct.pack(">iBqq", self.sender.id, ROLES.index(self.sender.role), self.epoch, self.sequence)
                + struct.pack(">i", len(name))
                + name
                + type_hash
                + struct.pack(">i", len(payload))
                + payload
                + bytes([len(batch), index])
            )
        digests = b"".join(_digest(head[:-2]) for head in heads)
        signature = self._key.sign(SIGNED_TAG + digests).signature
        return [head + digests + signature for head in heads]

    def publish(self, lc: Any, channel: str, msg: Any) -> None:
        lc.publish(channel, self.wrap(channel, msg.encode()))


class Verifier:
    """Opens envelopes from any sender of a team, refusing forgeries and replays by kind (``refused``)."""

    def __init__(self, team: Team):
        self.team = team
        self.refused = {kind: 0 for kind in REFUSALS}
        self._seen: dict[int, tuple[int, int, int]] = {}  # sender: (epoch, highest sequence, window bits)

    def _refuse(self, kind: str) -> Refused:
        self.refused[kind] += 1
        return Refused(kind)

    def open(self, channel: str, data: bytes) -> tuple[bytes, Sender]:
        """The payload and sender of a genuine, fresh envelope on ``channel``; raises Refused otherwise."""
        from nacl.exceptions import BadSignatureError
        from nacl.signing import VerifyKey

        e = _parse(data)
        if e is None:
            raise self._refuse("unsigned")
        sender = self.team.find(e.sender)
        if sender is None:
            raise self._refuse("unknown sender")
        if e.role != ROLES.index(sender.role) or e.channel != channel or not may_publish(sender, channel):
            raise self._refuse("wrong role for the channel")
        if _digest(data[: e.digested]) != e.batch[32 * e.batch_index : 32 * e.batch_index + 32]:
            raise self._refuse("bad signature")  # not one of the messages the signature covers
        try:
            VerifyKey(sender.public_key).verify(SIGNED_TAG + e.batch, e.signature)
        except BadSignatureError:
            raise self._refuse("bad signature") from None
        epoch, highest, window = self._seen.get(sender.id, (-1, 0, 0))
        if e.epoch < epoch:
            raise self._refuse("stale epoch")
        if e.sequence < 1:
            raise self._refuse("replay")
        if e.epoch > epoch:
            epoch, highest, window = e.epoch, 0, 0
        if e.sequence > highest:
            window = ((window << min(e.sequence - highest, REPLAY_WINDOW)) | 1) & ((1 << REPLAY_WINDOW) - 1)
            highest = e.sequence
        else:
            back = highest - e.sequence
            if back >= REPLAY_WINDOW or window >> back & 1:
                raise self._refuse("replay")
            window |= 1 << back
        self._seen[sender.id] = (epoch, highest, window)
        return e.payload, sender


@dataclass(frozen=True)
class _Envelope:
    sender: int
    role: int
    epoch: int
    sequence: int
    channel: str
    payload: bytes
    digested: int  # bytes through the payload: what its digest covers
    batch_index: int
    batch: bytes
    signature: bytes


def _digest(data: bytes) -> bytes:
    return hashlib.blake2b(data, digest_size=32).digest()


def _parse(data: bytes) -> _Envelope | None:
    """An encoded signed_envelope_t read in place (msgs_lcm/signed_envelope_t.lcm), or None when it is not one."""
    if len(data) < 33 or data[:8] != _envelope_hash():
        return None
    sender, role, epoch, sequence, channel_bytes = struct.unpack_from(">ibqqi", data, 8)
    at = 33
    if not 1 <= channel_bytes <= 256 or len(data) < at + channel_bytes + 12 or data[at + channel_bytes - 1] != 0:
        return None
    try:
        channel = data[at : at + channel_bytes - 1].decode()
    except UnicodeDecodeError:
        return None
    at += channel_bytes + 8
    (size,) = struct.unpack_from(">i", data, at)
    at += 4
    if size < 0 or len(data) < at + size + 2:
        return None
    payload = bytes(data[at : at + size])
    digested = at + size
    batch_size, batch_index = struct.unpack_from(">bb", data, digested)
    if not 1 <= batch_size <= MAX_BATCH or not 0 <= batch_index < batch_size:
        return None
    at = digested + 2 + 32 * batch_size
    if len(data) != at + 64:
        return None
    return _Envelope(
        sender,
        role,
        epoch,
        sequence,
        channel,
        payload,
        digested,
        batch_index,
        bytes(data[digested + 2 : at]),
        bytes(data[at:]),
    )


class MocapSource:
    """A motion-capture source of the team (docs/security.md): publishes each frame of poses, signed with the key
    of a ``mocap`` sender, on ``COPULACOV_MOCAP``, as copulacov-mocap-sim does. The robots take these frames as
    they come (real time): a frame's ``utime`` is the wall clock when it was taken, from which a robot credits
    the sensing of the interval since the previous frame.

    ``team`` and ``key`` are a team file and a private key file (or a loaded Team and key); ``lcm_url`` the
    robots' LCM URL (LCM's default when None)."""

    def __init__(
        self,
        team: Team | str | os.PathLike[str],
        key: tuple[int, bytes] | str | os.PathLike[str],
        robots: int,
        lcm_url: str | None = None,
    ):
        import lcm

        team = team if isinstance(team, Team) else load_team(team)
        key = key if isinstance(key, tuple) else load_key(key)
        self.signer = Signer(team, key)
        if self.signer.sender.role != "mocap":
            raise ValueError(
                f"key of sender {self.signer.sender.id} ({self.signer.sender.name}): the team file "
                f"gives it the role {self.signer.sender.role}, not mocap"
            )
        if robots < 1:
            raise ValueError(f"robots = {robots}: a frame holds at least one robot")
        self.robots = robots
        self.lcm = lcm.LCM(lcm_url) if lcm_url else lcm.LCM()
        self.step = 0

    def publish(self, poses: dict[int, tuple[float, float, float]], utime: int | None = None) -> None:
        """One frame: ``poses`` maps a robot id (0 … robots − 1) to its (x [m], y [m], heading [rad]); a robot not
        in it is untracked in this frame (the robot stops once its estimate is stale). ``utime``: when the frame
        was taken, microseconds since 1970 (default: now)."""
        from copulacov_msgs import mocap_poses_t

        for k, pose in poses.items():
            if not (isinstance(k, int) and 0 <= k < self.robots):
                raise ValueError(f"poses: robot id {k!r}: expected 0 to {self.robots - 1}")
            if len(pose) != 3 or not all(math.isfinite(v) for v in pose):
                raise ValueError(f"poses[{k}] = {pose!r}: expected finite (x, y, heading)")
        m = mocap_poses_t()
        m.utime = time.time_ns() // 1000 if utime is None else int(utime)
        m.step = self.step
        m.last_frame = 0
        m.covered_fraction = float("nan")  # only a simulator knows the truth
        m.num_robots = self.robots
        m.robot_id = list(range(self.robots))
        m.x_m = [float(poses[k][0]) if k in poses else 0.0 for k in range(self.robots)]
        m.y_m = [float(poses[k][1]) if k in poses else 0.0 for k in range(self.robots)]
        m.theta_rad = [float(poses[k][2]) if k in poses else 0.0 for k in range(self.robots)]
        m.tracked = [1 if k in poses else 0 for k in range(self.robots)]
        self.signer.publish(self.lcm, "COPULACOV_MOCAP", m)
        self.step += 1
