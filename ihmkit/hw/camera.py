"""A planar object pose source from ArUco markers seen by a camera (``vision`` extra).

:class:`ArucoPoseSource` implements :class:`~ihmkit.hw.interfaces.PoseSource`. Each
frame from an injected frame source is searched for known markers
(``cv2.aruco.ArucoDetector``, sub-pixel corners); each marker's 3D pose in the camera
comes from ``cv2.solvePnP`` on its four corners with ``SOLVEPNP_IPPE_SQUARE``, and is
chained to the object and to the hand frame:

.. math::

    T^{hand}_{obj} = T^{hand}_{cam} \\, T^{cam}_{marker} \\, T^{marker}_{obj}

The planar pose is the translation's ``(x, y)`` and the angle of the object's x axis
in the hand's xy plane, ``atan2(R[1, 0], R[0, 0])``. With several known markers in
view the positions are averaged and the angles circularly averaged.

Frames
------
Transforms are 4x4 homogeneous matrices in metres. The marker frame is OpenCV's
IPPE_SQUARE convention: origin at the marker centre, x to the right and y up in the
printed marker image, z out of the marker face; its corners (top-left, top-right,
bottom-right, bottom-left) are at ``(-s/2, s/2, 0)``, ``(s/2, s/2, 0)``,
``(s/2, -s/2, 0)``, ``(-s/2, -s/2, 0)`` for marker size ``s``. The camera frame is
OpenCV's: x right, y down in the image, z along the optical axis. The hand frame is
the one of :class:`~ihmkit.state.Pose2D` (origin at the left finger joint, +x toward
the right joint, +y along the fingers, +z out of the palm plane).

A recorded video stands in for a camera: :meth:`ArucoPoseSource.open` on a video file
plays it through :class:`VideoFilePlayer`, one frame at each frame's own time stamp
(or at the file's frame rate), as a camera would deliver them, not as fast as OpenCV
decodes (hundreds of frames per second, which would leave a loop with stale poses
after a fraction of the recording).

``cv2`` is imported when a source is built, never by ``import ihmkit``.
"""

from __future__ import annotations

import json
import math
import os
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ihmkit._optional import require
from ihmkit._validation import check_array, check_scalar
from ihmkit.errors import ConfigurationError, DisconnectedError, StaleFeedbackError
from ihmkit.hw.interfaces import StampedPose
from ihmkit.state import Pose2D

__all__ = [
    "CameraIntrinsics",
    "ArucoSetup",
    "ArucoPoseSource",
    "VideoFilePlayer",
    "check_transform",
    "load_transform",
    "marker_corners",
    "planar_pose_from_transform",
    "estimate_marker_transforms",
    "estimate_object_poses",
]


def check_transform(name: str, value: Any, tol: float = 1e-6) -> np.ndarray:
    """Return ``value`` as a rigid 4x4 float64 transform, or raise naming it.

    The upper-left 3x3 block must be a rotation (orthonormal, determinant +1, to
    ``tol``) and the last row ``[0, 0, 0, 1]``.
    """
    mat = check_array(name, value, (4, 4))
    rot = mat[:3, :3]
    if not np.allclose(mat[3], [0.0, 0.0, 0.0, 1.0], atol=tol):
        raise ConfigurationError(f"{name} last row must be [0, 0, 0, 1], got {mat[3]}")
    if not np.allclose(rot @ rot.T, np.eye(3), atol=tol) or np.linalg.det(rot) <= 0.0:
        raise ConfigurationError(f"{name} upper-left 3x3 must be a rotation")
    mat.setflags(write=False)
    return mat


def load_transform(path: str | os.PathLike, name: str = "transform") -> np.ndarray:
    """Read a rigid 4x4 transform, m, from a JSON file holding it as four rows of four.

    The format the examples' ``--camera-to-hand`` takes: ``[[r00, r01, r02, tx], ...,
    [0, 0, 0, 1]]``, checked by :func:`check_transform`.

    Raises
    ------
    ConfigurationError
        The file cannot be read, is not JSON, or does not hold a rigid 4x4 transform
        (the message names the file and ``name``).
    """
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except OSError as err:
        raise ConfigurationError(f"cannot read {name} {os.fspath(path)!r}: {err.strerror}") from err
    except ValueError as err:  # JSONDecodeError, UnicodeDecodeError
        raise ConfigurationError(f"{name} {os.fspath(path)!r} is not JSON: {err}") from err
    try:
        return check_transform(f"{name} in {os.fspath(path)!r}", np.asarray(data, dtype=float))
    except (TypeError, ValueError) as err:
        if isinstance(err, ConfigurationError):
            raise
        raise ConfigurationError(
            f"{name} in {os.fspath(path)!r} must be four rows of four numbers: {err}"
        ) from err


@dataclass(frozen=True, slots=True)
class CameraIntrinsics:
    """Pinhole intrinsics as OpenCV calibrates them.

    Parameters
    ----------
    matrix : array-like, shape (3, 3)
        Camera matrix ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``, pixels.
    distortion : array-like, shape (n,)
        Distortion coefficients ``(k1, k2, p1, p2[, k3[, ...]])``, n in 0, 4, 5, 8,
        12 or 14.
    """

    matrix: np.ndarray
    distortion: np.ndarray = field(default_factory=lambda: np.zeros(5))

    def __post_init__(self) -> None:
        mat = check_array("CameraIntrinsics.matrix", self.matrix, (3, 3))
        if mat[0, 0] <= 0 or mat[1, 1] <= 0 or not np.allclose(mat[2], [0, 0, 1]):
            raise ConfigurationError(
                f"camera matrix must have fx, fy > 0 and last row 0 0 1: {mat}"
            )
        dist = check_array("CameraIntrinsics.distortion", self.distortion, (None,))
        if dist.size not in (0, 4, 5, 8, 12, 14):
            raise ConfigurationError(
                f"distortion needs 0/4/5/8/12/14 coefficients, got {dist.size}"
            )
        mat.setflags(write=False)
        dist.setflags(write=False)
        object.__setattr__(self, "matrix", mat)
        object.__setattr__(self, "distortion", dist)

    @classmethod
    def from_focal(
        cls, fx: float, fy: float, cx: float, cy: float, distortion=()
    ) -> CameraIntrinsics:
        """Build from focal lengths and principal point, pixels."""
        return cls(np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]]), distortion)

    @classmethod
    def from_opencv_file(
        cls,
        path: str,
        matrix_key: str = "camera_matrix",
        distortion_key: str = "distortion_coefficients",
    ) -> CameraIntrinsics:
        """Read a calibration saved with ``cv2.FileStorage`` (YAML, XML or JSON).

        The key names default to those of OpenCV's calibration sample.

        Raises
        ------
        ConfigurationError
            If the file cannot be read or lacks either key.
        """
        cv2 = require("cv2")

        if not os.path.isfile(path):  # before OpenCV, which would print its own error
            raise ConfigurationError(f"cannot read camera calibration {path!r}: no such file")
        try:
            store = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
        except (cv2.error, SystemError) as err:  # a file OpenCV cannot parse
            detail = " ".join(str(err.__cause__ or err).split())
            raise ConfigurationError(
                f"camera calibration {path!r} is not an OpenCV YAML/XML/JSON file: {detail}"
            ) from err
        try:
            if not store.isOpened():
                raise ConfigurationError(f"cannot read camera calibration {path!r}")
            matrix = store.getNode(matrix_key).mat()
            distortion = store.getNode(distortion_key).mat()
        finally:
            store.release()
        if matrix is None or distortion is None:
            raise ConfigurationError(
                f"{path!r} needs matrices {matrix_key!r} and {distortion_key!r}"
            )
        return cls(matrix, np.ravel(distortion))

    def save_opencv_file(
        self,
        path: str,
        matrix_key: str = "camera_matrix",
        distortion_key: str = "distortion_coefficients",
    ) -> None:
        """Write the intrinsics with ``cv2.FileStorage`` (format from the suffix)."""
        cv2 = require("cv2")

        store = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
        try:
            store.write(matrix_key, np.array(self.matrix))
            # An empty matrix reads back as None: write no distortion as five zeros.
            dist = self.distortion if self.distortion.size else np.zeros(5)
            store.write(distortion_key, np.array(dist).reshape(1, -1))
        finally:
            store.release()


@dataclass(frozen=True, slots=True)
class ArucoSetup:
    """Everything needed to turn an image into an object pose in the hand frame.

    Parameters
    ----------
    intrinsics : CameraIntrinsics
        The camera's calibration.
    marker_size : float
        Side of the marker's black square, m.
    markers : mapping of int to array-like, shape (4, 4)
        Marker id to ``T_marker_object``, the object frame expressed in that marker's
        frame (identity when the object frame is the marker frame). Other ids are
        ignored.
    camera_to_hand : array-like, shape (4, 4)
        ``T_hand_camera``: maps camera-frame coordinates to hand-frame coordinates.
    dictionary : str
        Name of a predefined ``cv2.aruco`` dictionary, e.g. ``"DICT_4X4_50"``.
    flat_markers : bool
        The markers lie flat, facing the hand's +z (the usual planar-manipulation
        rig). Each marker's estimated rotation is then replaced by the rotation about
        the hand's z axis nearest to it before the marker-to-object offset is applied.
        A small marker seen face-on has a poorly observed tilt (a few degrees of
        error is common), which an offset of ``h`` turns into ``h * tilt`` of
        position error; its centre and in-plane angle are well observed.
    """

    intrinsics: CameraIntrinsics
    marker_size: float
    markers: Mapping[int, np.ndarray]
    camera_to_hand: np.ndarray = field(default_factory=lambda: np.eye(4))
    dictionary: str = "DICT_4X4_50"
    flat_markers: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.intrinsics, CameraIntrinsics):
            raise ConfigurationError("intrinsics must be a CameraIntrinsics")
        size = check_scalar("marker_size", self.marker_size, positive=True)
        object.__setattr__(self, "marker_size", size)
        if not self.markers:
            raise ConfigurationError("markers must name at least one marker id")
        markers = {
            int(mid): check_transform(f"markers[{mid}]", t) for mid, t in self.markers.items()
        }
        object.__setattr__(self, "markers", markers)
        object.__setattr__(
            self, "camera_to_hand", check_transform("camera_to_hand", self.camera_to_hand)
        )
        if not self.dictionary.startswith("DICT_"):
            raise ConfigurationError(
                f"dictionary must be a cv2.aruco DICT_* name: {self.dictionary!r}"
            )

    @classmethod
    def from_files(
        cls,
        intrinsics: str | os.PathLike,
        marker_size: float,
        markers: int | Mapping[int, Any],
        camera_to_hand: str | os.PathLike | None = None,
        **kwargs: Any,
    ) -> ArucoSetup:
        """Build from the files a camera setup is kept in.

        Parameters
        ----------
        intrinsics : str or Path
            The camera's calibration, as ``cv2.FileStorage`` writes it (YAML, XML or
            JSON; :meth:`CameraIntrinsics.from_opencv_file`).
        marker_size : float
            Side of the markers' black squares, m.
        markers : int or mapping of int to array-like, shape (4, 4)
            One marker id whose frame is the object frame, or ids to ``T_marker_object``.
        camera_to_hand : str or Path, optional
            JSON file with ``T_hand_camera`` (:func:`load_transform`); identity if None.
        **kwargs
            ``dictionary``, ``flat_markers``.

        Raises
        ------
        ConfigurationError
            A file that cannot be read or holds no valid calibration or transform (the
            message names the file), or an invalid marker size or id.
        MissingDependencyError
            OpenCV is not installed (reading the intrinsics needs it).
        """
        if isinstance(markers, bool) or not isinstance(markers, int | Mapping):
            raise ConfigurationError(
                f"markers must be a marker id or a mapping of ids to transforms, got {markers!r}"
            )
        marker_map = {markers: np.eye(4)} if isinstance(markers, int) else markers
        hand = (
            np.eye(4)
            if camera_to_hand is None
            else load_transform(camera_to_hand, "camera-to-hand transform")
        )
        return cls(
            CameraIntrinsics.from_opencv_file(intrinsics),
            marker_size,
            marker_map,
            camera_to_hand=hand,
            **kwargs,
        )


def marker_corners(marker_size: float) -> np.ndarray:
    """The marker's corners in its own frame (IPPE_SQUARE order), m, shape (4, 3)."""
    h = 0.5 * check_scalar("marker_size", marker_size, positive=True)
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


def planar_pose_from_transform(hand_to_object: np.ndarray) -> Pose2D:
    """Project ``T_hand_object`` (4x4) onto the hand plane: ``(x, y, theta)``."""
    mat = np.asarray(hand_to_object, dtype=np.float64)
    return Pose2D(float(mat[0, 3]), float(mat[1, 3]), math.atan2(mat[1, 0], mat[0, 0]))


def _make_detector(setup: ArucoSetup) -> Any:
    cv2 = require("cv2")

    try:
        dict_id = getattr(cv2.aruco, setup.dictionary)
    except AttributeError as err:
        raise ConfigurationError(f"unknown ArUco dictionary {setup.dictionary!r}") from err
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    return cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(dict_id), params)


def estimate_marker_transforms(
    image: np.ndarray, setup: ArucoSetup, detector: Any = None
) -> dict[int, np.ndarray]:
    """Find the setup's markers in ``image``; return id -> ``T_camera_marker`` (4x4).

    Markers whose id is not in ``setup.markers`` are ignored; an image without any
    known marker gives an empty dict.
    """
    cv2 = require("cv2")

    det = _make_detector(setup) if detector is None else detector
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] in (3, 4):
        img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY if img.shape[2] == 3 else cv2.COLOR_BGRA2GRAY)
    elif img.ndim != 2:
        raise ConfigurationError(f"image must be grey (h, w) or BGR(A) (h, w, 3|4): {img.shape}")
    corners, ids, _rejected = det.detectMarkers(img)
    out: dict[int, np.ndarray] = {}
    if ids is None:
        return out
    obj = marker_corners(setup.marker_size)
    for quad, mid in zip(corners, ids.ravel(), strict=True):
        mid = int(mid)
        if mid not in setup.markers or mid in out:
            continue
        ok, rvec, tvec = cv2.solvePnP(
            obj,
            np.asarray(quad, dtype=np.float64).reshape(4, 2),
            setup.intrinsics.matrix,
            setup.intrinsics.distortion,
            flags=cv2.SOLVEPNP_IPPE_SQUARE,
        )
        if not ok:
            continue
        rot, _ = cv2.Rodrigues(rvec)
        mat = np.eye(4)
        mat[:3, :3] = rot
        mat[:3, 3] = np.ravel(tvec)
        out[mid] = mat
    return out


def estimate_object_poses(
    image: np.ndarray, setup: ArucoSetup, detector: Any = None
) -> dict[int, Pose2D]:
    """Object pose in the hand frame from each known marker in ``image`` (id -> pose)."""
    poses = {}
    for mid, cam_marker in estimate_marker_transforms(image, setup, detector).items():
        hand_marker = setup.camera_to_hand @ cam_marker
        if setup.flat_markers:
            hand_marker = _flatten(hand_marker)
        poses[mid] = planar_pose_from_transform(hand_marker @ setup.markers[mid])
    return poses


def _flatten(mat: np.ndarray) -> np.ndarray:
    """Keep a transform's translation; replace its rotation by the nearest about z."""
    yaw = math.atan2(mat[1, 0] - mat[0, 1], mat[0, 0] + mat[1, 1])
    c, s = math.cos(yaw), math.sin(yaw)
    out = np.eye(4)
    out[:2, :2] = [[c, -s], [s, c]]
    out[:3, 3] = mat[:3, 3]
    return out


def _fuse(poses: list[Pose2D]) -> Pose2D:
    x = sum(p.x for p in poses) / len(poses)
    y = sum(p.y for p in poses) / len(poses)
    theta = math.atan2(sum(math.sin(p.theta) for p in poses), sum(math.cos(p.theta) for p in poses))
    return Pose2D(x, y, theta)


_PLAYER_NAP = 0.05  # s, longest single sleep of a player waiting for a frame's time


class VideoFilePlayer:
    """A recorded video played in real time: :meth:`read` returns each frame when it is due.

    Frame ``k`` is due at ``start + t_k``, where ``start`` is the clock time of the
    first :meth:`read` and ``t_k`` the frame's time stamp in the file
    (``CAP_PROP_POS_MSEC`` after decoding it), or ``k / fps`` when the file gives no
    increasing time stamps (or ``fps`` is given: then the file is played at ``fps``).
    A reader that falls behind gets the next frame at once (frames are not dropped),
    so the pose stamps stay those of the reader's clock.

    Parameters
    ----------
    capture : VideoCapture-like
        An opened ``cv2.VideoCapture`` of a file (``read()``, ``get()``,
        ``release()``). The player owns it.
    fps : float, optional
        Play at this rate, frames/s, instead of the file's time stamps.
    clock : callable
        Monotonic clock, s.
    sleep : callable
        ``sleep(seconds)``, used to wait for a frame's time.

    Raises
    ------
    ConfigurationError
        If ``fps`` is not positive, or the file has neither a frame rate nor ``fps``
        is given.
    """

    def __init__(
        self,
        capture: Any,
        *,
        fps: float | None = None,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        cv2 = require("cv2")

        self._pos_msec = cv2.CAP_PROP_POS_MSEC
        self._fixed_rate = fps is not None
        if fps is None:
            fps = float(capture.get(cv2.CAP_PROP_FPS) or 0.0)
            if not math.isfinite(fps) or fps <= 0.0:
                raise ConfigurationError(
                    "the video file has no frame rate: give fps= (frames/s) to play it"
                )
        self.fps = check_scalar("fps", fps, positive=True)
        self._capture = capture
        self._clock = clock
        self._sleep = sleep
        self._start: float | None = None
        self._last_t = -math.inf
        self._released = threading.Event()
        self.frames_read = 0
        """Frames returned so far."""
        self.ended = False
        """True once the file has no more frames."""

    def read(self) -> tuple[bool, np.ndarray | None]:
        """The next frame, once it is due: ``(True, image)``, or ``(False, None)`` at the end."""
        if self._released.is_set() or self.ended:
            return False, None
        ok, image = self._capture.read()
        if not ok:
            self.ended = True
            return False, None
        k = self.frames_read
        self.frames_read += 1
        stamp = k / self.fps
        if not self._fixed_rate:
            msec = float(self._capture.get(self._pos_msec))
            if math.isfinite(msec) and msec / 1000.0 > self._last_t:
                stamp = msec / 1000.0
            elif k > 0:
                stamp = self._last_t + 1.0 / self.fps
        self._last_t = stamp
        if self._start is None:
            self._start = self._clock() - stamp
        due = self._start + stamp
        while not self._released.is_set():
            wait = due - self._clock()
            if wait <= 0.0:
                break
            self._sleep(min(wait, _PLAYER_NAP))
        return True, image

    def get(self, prop: int) -> float:
        """A property of the underlying capture (``cv2.CAP_PROP_*``)."""
        return self._capture.get(prop)

    def release(self) -> None:
        """Stop waiting and release the capture. Idempotent."""
        if not self._released.is_set():
            self._released.set()
            self._capture.release()


def _is_video_file(device: Any) -> bool:
    return isinstance(device, str | os.PathLike) and os.path.isfile(device)


class ArucoPoseSource:
    """The latest object pose from ArUco markers, as a :class:`PoseSource`.

    Parameters
    ----------
    frames : callable or VideoCapture-like
        Either a callable returning an image (or None when no frame is available),
        or an object whose ``read()`` returns ``(ok, image)`` like ``cv2.VideoCapture``.
        The source owns it: :meth:`close` calls its ``release()`` if it has one.
    setup : ArucoSetup
        Intrinsics, marker size, dictionary and the frame transforms.
    max_age : float
        Default age limit, s, for :meth:`latest`.
    clock : callable
        Monotonic clock, s; each pose is stamped when its frame was grabbed.

    Notes
    -----
    Call :meth:`update` from the control loop (one frame each call), or :meth:`start`
    a background thread that updates continuously (a real camera's ``read()`` blocks
    for a frame period).
    """

    def __init__(
        self,
        frames: Any,
        setup: ArucoSetup,
        *,
        max_age: float = 0.1,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not isinstance(setup, ArucoSetup):
            raise ConfigurationError("setup must be an ArucoSetup")
        if not (callable(frames) or hasattr(frames, "read")):
            raise ConfigurationError("frames must be a callable or have read() -> (ok, image)")
        self.setup = setup
        self.max_age = check_scalar("max_age", max_age, positive=True)
        self._frames = frames
        self._clock = clock
        self._detector = _make_detector(setup)
        self._lock = threading.Lock()
        self._latest: StampedPose | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._closed = False
        self._thread_error: Exception | None = None
        self.frames_seen = 0
        """Frames grabbed so far."""
        self.frames_without_pose = 0
        """Frames grabbed in which no known marker was found (or no frame came)."""

    @classmethod
    def open(
        cls,
        device: int | str,
        setup: ArucoSetup,
        *,
        width: int | None = None,
        height: int | None = None,
        fps: float | None = None,
        realtime: bool = True,
        sleep: Callable[[float], None] = time.sleep,
        **kwargs: Any,
    ) -> ArucoPoseSource:
        """Open a camera (index or device path) or a video file with ``cv2.VideoCapture``.

        For a camera, ``width``, ``height`` and ``fps`` are requested from the driver
        when given; the calibration in ``setup`` must be for the resolution actually
        delivered. A video file (a regular file) is played in real time by a
        :class:`VideoFilePlayer` (at its time stamps, or at ``fps`` if given) unless
        ``realtime`` is False, which reads it as fast as it decodes. ``sleep`` is the
        player's; other keyword arguments (``clock``, ``max_age``) go to the
        constructor.

        Raises
        ------
        DisconnectedError
            If OpenCV cannot open ``device`` (the message names it).
        ConfigurationError
            If a video file has no frame rate and no ``fps`` is given.
        """
        cv2 = require("cv2")

        is_file = _is_video_file(device)
        capture = cv2.VideoCapture(os.fspath(device) if is_file else device)
        if not capture.isOpened():
            capture.release()
            what = "video file" if is_file else "camera"
            raise DisconnectedError(f"{what} {device!r} could not be opened by OpenCV")
        if is_file:
            frames: Any = capture
            try:
                if realtime:
                    clock = kwargs.get("clock", time.monotonic)
                    frames = VideoFilePlayer(capture, fps=fps, clock=clock, sleep=sleep)
                return cls(frames, setup, **kwargs)
            except BaseException:
                capture.release()
                raise
        for prop, value in (
            (cv2.CAP_PROP_FRAME_WIDTH, width),
            (cv2.CAP_PROP_FRAME_HEIGHT, height),
            (cv2.CAP_PROP_FPS, fps),
        ):
            if value is not None:
                capture.set(prop, float(value))
        try:
            return cls(capture, setup, **kwargs)
        except BaseException:
            capture.release()
            raise

    def _grab(self) -> np.ndarray | None:
        if hasattr(self._frames, "read"):
            ok, image = self._frames.read()
            return image if ok else None
        return self._frames()

    def update(self) -> bool:
        """Grab one frame and look for the object; True if a fresh pose was stored."""
        image = self._grab()
        stamp = self._clock()
        with self._lock:
            self.frames_seen += 1
        poses = (
            []
            if image is None
            else list(estimate_object_poses(image, self.setup, self._detector).values())
        )
        with self._lock:
            if not poses:
                self.frames_without_pose += 1
                return False
            self._latest = StampedPose(_fuse(poses), stamp)
            return True

    def latest(self, max_age: float | None = None) -> StampedPose:
        """The newest pose, if it is at most ``max_age`` s old (default :attr:`max_age`).

        Raises
        ------
        StaleFeedbackError
            If no pose was ever seen, or the newest one is too old.
        """
        limit = (
            self.max_age if max_age is None else check_scalar("max_age", max_age, nonnegative=True)
        )
        with self._lock:
            latest = self._latest
        cause = self._thread_error
        if latest is None:
            raise StaleFeedbackError(
                "no object pose yet: no known ArUco marker has been seen"
            ) from cause
        age = self._clock() - latest.stamp
        if age > limit:
            ended = getattr(self._frames, "ended", False) is True
            raise StaleFeedbackError(
                f"object pose is {age:.3f} s old, more than the {limit:.3f} s allowed"
                + ("" if cause is None else f" (camera thread stopped: {cause!r})")
                + (" (the video file has ended)" if ended else "")
            ) from cause
        return latest

    def start(self) -> None:
        """Update continuously in a daemon thread until :meth:`close`."""
        if self._closed:
            raise ConfigurationError("pose source is closed")
        if self._thread is not None:
            return
        self._thread = threading.Thread(target=self._run, name="ArucoPoseSource", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                found = self.update()
            except Exception as err:  # kept and reported by latest()
                self._thread_error = err
                return
            if not found:
                self._stop.wait(0.005)  # a frame source without frames must not spin

    def close(self) -> None:
        """Stop the thread (if any) and release the frame source. Idempotent."""
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        release = getattr(self._frames, "release", None)
        if callable(release):
            release()

    def __enter__(self) -> ArucoPoseSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
