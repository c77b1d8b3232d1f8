"""``geograsp render BAG --out clip.gif|clip.mp4``: a clip of a recording, rendered headless.

The arm and hand are the recording's own ``/robot_description`` (the URDF the simulator loaded),
posed by ``/joint_states``; the object is placed by ``/tf`` (``base`` -> ``object``) and drawn as
``/sim/scene`` describes it; the grasp surface is the controller's (``/controller/scene``). Each
frame is drawn by PyBullet's software renderer (TinyRenderer: no display, no GPU) and gets an
overlay with the simulated time and the task state (``/grasp/status``). A progress bar goes to
stderr while it renders.

GIF is written with Pillow, MP4 (H.264) with the ffmpeg of imageio-ffmpeg.
"""

from __future__ import annotations

import math
import sys
import tempfile
from bisect import bisect_right
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from geograsp_core.errors import GeograspError
from geograsp_core.quiet_import import import_quietly

from geograsp_ros import topics

from .bag_tools import READ_ERRORS, default_names, graph_namespace, mcap_path, unreadable

# the topics read, by their names in the default namespace (a namespaced recording's are mapped)
DESCRIPTION, JOINTS, TF, SIM_SCENE, CONTROLLER_SCENE, STATUS = TOPICS = default_names(
    topics.ROBOT_DESCRIPTION,
    topics.JOINT_STATES,
    topics.TF,
    topics.SIM_SCENE,
    topics.CONTROLLER_SCENE,
    topics.GRASP_STATUS,
)
FORMATS = (".gif", ".mp4")


class RenderError(GeograspError):
    """The clip cannot be made.

    The recording lacks what it needs, or the options are out of range.
    """


@dataclass(frozen=True)
class RenderOptions:
    fps: float = 25.0  # frames per second of simulated time
    width: int = 640  # px
    height: int = 480  # px
    speed: float = 1.0  # simulated s per clip s (0.5: half speed)
    start: float = 0.0  # s from the recording's first stamp
    end: float | None = None  # s from the first stamp (None: to the end)

    def check(self) -> None:
        if not (1.0 <= self.fps <= 120.0):
            raise RenderError(f"fps must be within 1 .. 120, got {self.fps}")
        if not (16 <= self.width <= 3840 and 16 <= self.height <= 2160):
            raise RenderError(
                f"the size must be within 16x16 .. 3840x2160 px, got {self.width}x{self.height}"
            )
        if not (0.01 <= self.speed <= 100.0):
            raise RenderError(f"speed must be within 0.01 .. 100, got {self.speed}")
        if self.start < 0 or (self.end is not None and self.end <= self.start):
            raise RenderError(f"need 0 <= start < end, got start {self.start}, end {self.end}")


@dataclass
class Recording:
    """What a clip is made of, by simulated time (ns)."""

    urdf: str = ""
    joint_stamps: list[int] = field(default_factory=list)
    joints: list[dict[str, float]] = field(default_factory=list)
    object_stamps: list[int] = field(default_factory=list)
    object_poses: list[np.ndarray] = field(default_factory=list)
    object_shape: tuple[int, tuple[float, float, float]] | None = None  # (Marker type, scale)
    surface: object | None = None  # a visualization_msgs Marker
    states: list[tuple[int, str]] = field(default_factory=list)


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _pose(translation, rotation) -> np.ndarray:
    from geograsp_core.transforms import quaternion_to_matrix

    T = np.eye(4)
    T[:3, :3] = quaternion_to_matrix(rotation.x, rotation.y, rotation.z, rotation.w)
    T[:3, 3] = (translation.x, translation.y, translation.z)
    return T


def read_recording(bag: Path | str) -> Recording:
    """Return the messages a clip needs.

    Raises :class:`RenderError` when the recording has no robot or no joint states (recordings made
    before the simulator published its description).
    """
    path = mcap_path(bag)
    try:
        return _read_recording(path)
    except READ_ERRORS as exc:
        raise unreadable(path, exc) from exc


def _read_recording(path: Path) -> Recording:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    rec = Recording()
    namespace = graph_namespace(path)
    with path.open("rb") as f:
        for _schema, channel, _message, msg in make_reader(
            f, decoder_factories=[DecoderFactory()]
        ).iter_decoded_messages(topics=[namespace + t for t in TOPICS], log_time_order=True):
            topic = channel.topic[len(namespace):]
            if topic == DESCRIPTION:
                rec.urdf = msg.data
            elif topic == JOINTS:
                rec.joint_stamps.append(_ns(msg.header.stamp))
                rec.joints.append(dict(zip(msg.name, msg.position)))
            elif topic == TF:
                for t in msg.transforms:
                    if t.child_frame_id == "object" and t.header.frame_id == "base":
                        rec.object_stamps.append(_ns(t.header.stamp))
                        rec.object_poses.append(
                            _pose(t.transform.translation, t.transform.rotation)
                        )
            elif topic == SIM_SCENE:
                for m in msg.markers:
                    if m.ns == "object":
                        rec.object_shape = (m.type, (m.scale.x, m.scale.y, m.scale.z))
            elif topic == CONTROLLER_SCENE and rec.surface is None:
                rec.surface = next((m for m in msg.markers if m.ns == "surface"), None)
            elif topic == STATUS:
                rec.states.append((_ns(msg.header.stamp), msg.state_name))
    if not rec.urdf:
        raise RenderError(
            f"{path}: no /robot_description (the robot): record with a simulator that publishes it"
        )
    if not rec.joint_stamps:
        raise RenderError(f"{path}: no /joint_states: nothing moves")
    order = np.argsort(rec.joint_stamps, kind="stable")
    rec.joint_stamps = [rec.joint_stamps[i] for i in order]
    rec.joints = [rec.joints[i] for i in order]
    order = np.argsort(rec.object_stamps, kind="stable")
    rec.object_stamps = [rec.object_stamps[i] for i in order]
    rec.object_poses = [rec.object_poses[i] for i in order]
    rec.states.sort(key=lambda s: s[0])
    return rec


def _newest(stamps: list[int], values: list, t_ns: int):
    """Return the value of the newest stamp at or before ``t_ns`` (the first before the start)."""
    k = bisect_right(stamps, t_ns) - 1
    return values[max(k, 0)] if values else None


class _Scene:
    """A PyBullet DIRECT world holding the recorded robot, the object and the surface.

    Visual only.
    """

    def __init__(self, rec: Recording, width: int, height: int) -> None:
        pybullet = import_quietly("pybullet")

        self.pb = pybullet
        self.client = pybullet.connect(pybullet.DIRECT)
        self.width, self.height = width, height
        self._dir = tempfile.TemporaryDirectory(prefix="geograsp_render_")
        urdf = Path(self._dir.name) / "robot.urdf"
        urdf.write_text(rec.urdf)
        self.robot = pybullet.loadURDF(str(urdf), useFixedBase=True, physicsClientId=self.client)
        self.joint_index = {
            pybullet.getJointInfo(self.robot, j, physicsClientId=self.client)[1].decode(): j
            for j in range(pybullet.getNumJoints(self.robot, physicsClientId=self.client))
        }
        self.object = self._object_body(rec.object_shape) if rec.object_poses else None
        self._surface_body(rec.surface)
        self._floor()

    def _visual(self, kind: int, scale, rgba, position=(0, 0, 0), orientation=(0, 0, 0, 1)) -> int:
        from visualization_msgs.msg import Marker

        pb = self.pb
        sx, sy, sz = scale
        if kind == Marker.CUBE:
            shape = pb.createVisualShape(
                pb.GEOM_BOX,
                halfExtents=[sx / 2, sy / 2, sz / 2],
                rgbaColor=rgba,
                physicsClientId=self.client,
            )
        elif kind == Marker.CYLINDER:
            shape = pb.createVisualShape(
                pb.GEOM_CYLINDER,
                radius=sx / 2,
                length=sz,
                rgbaColor=rgba,
                physicsClientId=self.client,
            )
        else:
            shape = pb.createVisualShape(
                pb.GEOM_SPHERE, radius=sx / 2, rgbaColor=rgba, physicsClientId=self.client
            )
        return pb.createMultiBody(
            baseMass=0,
            baseVisualShapeIndex=shape,
            basePosition=list(position),
            baseOrientation=list(orientation),
            physicsClientId=self.client,
        )

    def _object_body(self, shape) -> int:
        from visualization_msgs.msg import Marker

        kind, scale = shape if shape is not None else (Marker.SPHERE, (0.1, 0.1, 0.1))
        return self._visual(kind, scale, [0.95, 0.45, 0.10, 1.0])

    def _surface_body(self, marker) -> None:
        """Return the grasp surface as its outline.

        TinyRenderer has no transparency, and a filled surface would hide the arm: a plane's
        square is drawn as four thin bars, a sphere as three great circles of beads.
        """
        from visualization_msgs.msg import Marker

        from geograsp_core.transforms import matrix_to_quaternion, quaternion_to_matrix

        if marker is None:
            return
        p, q = marker.pose.position, marker.pose.orientation
        R = quaternion_to_matrix(q.x, q.y, q.z, q.w)
        centre = np.array([p.x, p.y, p.z])
        colour = [0.20, 0.65, 0.30, 1.0]
        bar = 0.006
        if marker.type == Marker.CUBE:
            hx, hy = marker.scale.x / 2, marker.scale.y / 2
            orientation = list(matrix_to_quaternion(R))
            for offset, size in (
                ((0, hy, 0), (2 * hx, bar, bar)),
                ((0, -hy, 0), (2 * hx, bar, bar)),
                ((hx, 0, 0), (bar, 2 * hy, bar)),
                ((-hx, 0, 0), (bar, 2 * hy, bar)),
            ):
                self._visual(Marker.CUBE, size, colour, centre + R @ np.array(offset), orientation)
        else:
            radius = marker.scale.x / 2
            for k in range(3):
                for a in np.linspace(0.0, 2 * math.pi, 48, endpoint=False):
                    u = np.roll(np.array([math.cos(a), math.sin(a), 0.0]), k)
                    self._visual(Marker.SPHERE, (bar * 2,) * 3, colour, centre + radius * u)

    def _floor(self) -> None:
        pb = self.pb
        shape = pb.createVisualShape(
            pb.GEOM_BOX,
            halfExtents=[1.5, 1.5, 0.005],
            rgbaColor=[0.93, 0.93, 0.95, 1.0],
            physicsClientId=self.client,
        )
        pb.createMultiBody(
            baseMass=0,
            baseVisualShapeIndex=shape,
            basePosition=[0.3, 0, -0.006],
            physicsClientId=self.client,
        )

    def pose(self, joints: dict[str, float], object_pose: np.ndarray | None) -> None:
        pb = self.pb
        for name, value in joints.items():
            j = self.joint_index.get(name)
            if j is not None and math.isfinite(value):
                pb.resetJointState(self.robot, j, float(value), physicsClientId=self.client)
        if self.object is not None and object_pose is not None:
            from geograsp_core.transforms import matrix_to_quaternion

            pb.resetBasePositionAndOrientation(
                self.object,
                object_pose[:3, 3].tolist(),
                list(matrix_to_quaternion(object_pose[:3, :3])),
                physicsClientId=self.client,
            )

    def image(self, target, distance: float, yaw: float, pitch: float) -> np.ndarray:
        pb = self.pb
        view = pb.computeViewMatrixFromYawPitchRoll(
            list(target), distance, yaw, pitch, 0.0, 2, physicsClientId=self.client
        )
        proj = pb.computeProjectionMatrixFOV(
            45.0, self.width / self.height, 0.05, 20.0, physicsClientId=self.client
        )
        _, _, rgba, _, _ = pb.getCameraImage(
            self.width,
            self.height,
            view,
            proj,
            renderer=pb.ER_TINY_RENDERER,
            lightDirection=[1.0, -1.0, 2.0],
            shadow=0,
            physicsClientId=self.client,
        )
        return np.asarray(rgba, dtype=np.uint8).reshape(self.height, self.width, 4)[:, :, :3]

    def close(self) -> None:
        self.pb.disconnect(self.client)
        self._dir.cleanup()


def _camera(rec: Recording) -> tuple[np.ndarray, float]:
    """(target, distance): the box around the arm's reach and the object's path, seen whole."""
    points = [np.zeros(3), np.array([0.0, 0.0, 0.9])]
    points += [T[:3, 3] for T in rec.object_poses[::10] if np.all(np.abs(T[:3, 3]) < 5.0)]
    P = np.array(points)
    lo, hi = P.min(axis=0), P.max(axis=0)
    target = (lo + hi) / 2
    extent = float(np.max(hi - lo))
    return target, max(1.2, 1.5 * extent)


def _overlay(frame: np.ndarray, words: str) -> np.ndarray:
    from PIL import Image, ImageDraw

    image = Image.fromarray(frame)
    draw = ImageDraw.Draw(image)
    draw.rectangle([0, 0, image.width, 26], fill=(20, 22, 28))
    draw.text((8, 7), words, fill=(240, 240, 240))
    return np.asarray(image)


def _progress_bar(done: int, total: int, stream=None) -> None:
    stream = stream or sys.stderr
    width = 30
    filled = round(width * done / total)
    stream.write(f"\rrendering [{'#' * filled}{'.' * (width - filled)}] {done}/{total} frames")
    if done == total:
        stream.write("\n")
    stream.flush()


def render(
    bag: Path | str,
    out: Path | str,
    options: RenderOptions = RenderOptions(),
    progress=_progress_bar,
) -> tuple[Path, int]:
    """Render ``bag`` to ``out`` (.gif or .mp4).

    Returns (the clip, its frame count). Raises :class:`RenderError` (or
    :class:`~geograsp_recorder.bag_tools.BagError` for an unreadable file).
    """
    options.check()
    out = Path(out)
    if out.suffix.lower() not in FORMATS:
        raise RenderError(f"{out}: the clip must be .gif or .mp4")
    rec = read_recording(bag)
    t0 = rec.joint_stamps[0]
    last = rec.joint_stamps[-1]
    start = t0 + round(options.start * 1e9)
    stop = last if options.end is None else min(last, t0 + round(options.end * 1e9))
    if start > stop:
        raise RenderError(
            f"start {options.start} s is past the recording's end ({(last - t0) * 1e-9:.2f} s)"
        )
    step = round(1e9 * options.speed / options.fps)
    times = list(range(start, stop + 1, step))
    target, distance = _camera(rec)
    world = _Scene(rec, options.width, options.height)
    state_stamps, state_names = [s for s, _ in rec.states], [n for _, n in rec.states]
    frames = []
    try:
        for k, t in enumerate(times):
            world.pose(
                _newest(rec.joint_stamps, rec.joints, t),
                _newest(rec.object_stamps, rec.object_poses, t),
            )
            state = _newest(state_stamps, state_names, t) or ""
            frames.append(
                _overlay(
                    world.image(target, distance, 50.0, -12.0),
                    f"t = {(t - t0) * 1e-9:6.3f} s   {state}",
                )
            )
            if progress:
                progress(k + 1, len(times))
    finally:
        world.close()
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix.lower() == ".gif":
        from PIL import Image

        images = [Image.fromarray(f) for f in frames]
        images[0].save(
            out,
            save_all=True,
            append_images=images[1:],
            duration=round(1000 / options.fps),
            loop=0,
            optimize=False,
        )
    else:
        import imageio_ffmpeg

        writer = imageio_ffmpeg.write_frames(
            str(out),
            (options.width, options.height),
            fps=options.fps,
            codec="libx264",
            pix_fmt_out="yuv420p",
            macro_block_size=1,
            quality=7,
        )
        writer.send(None)
        for f in frames:
            writer.send(np.ascontiguousarray(f))
        writer.close()
    return out, len(frames)
