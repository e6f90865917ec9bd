"""ArucoPoseSource on synthetic frames that OpenCV renders with a known marker pose."""

import math
import threading
import time

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from ihmkit.errors import ConfigurationError, DisconnectedError, StaleFeedbackError  # noqa: E402
from ihmkit.hw.camera import (  # noqa: E402
    ArucoPoseSource,
    ArucoSetup,
    CameraIntrinsics,
    VideoFilePlayer,
    check_transform,
    estimate_object_poses,
    marker_corners,
)
from ihmkit.hw.interfaces import PoseSource  # noqa: E402
from ihmkit.sim import SimClock  # noqa: E402

WIDTH, HEIGHT = 640, 480
MARKER = 0.03  # m
DICT = "DICT_4X4_50"
INTRINSICS = CameraIntrinsics.from_focal(800.0, 800.0, 320.0, 240.0)


def rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def transform(rot, trans):
    mat = np.eye(4)
    mat[:3, :3] = rot
    mat[:3, 3] = trans
    return mat


# The camera 0.30 m above the palm plane, looking down (optical axis along -z of the
# hand), tilted 4 deg, image x along hand +x.
CAMERA_TO_HAND = transform(rot_x(math.pi + math.radians(4.0)), [0.031, 0.085, 0.30])
# Marker 7 is stuck on the object's top face 12 mm above the object frame, turned
# 30 deg; marker 3 sits beside it on a wider object.
MARKERS = {
    7: transform(rot_z(math.radians(30.0)), [0.0, 0.0, -0.012]),
    3: transform(rot_z(math.radians(-90.0)), [0.02, 0.0, -0.012]),
}


def object_to_marker(mid):
    """T_marker_object of the setup, inverted: T_object_marker."""
    return np.linalg.inv(MARKERS[mid])


def render(hand_to_object, ids=(7,), background=110, marker_px=240, margin=60):
    """Render the markers ``ids`` of an object at ``hand_to_object`` into a camera image."""
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, DICT))
    image = np.full((HEIGHT, WIDTH), background, dtype=np.uint8)
    cam_from_hand = np.linalg.inv(CAMERA_TO_HAND)
    for mid in ids:
        marker = cv2.aruco.generateImageMarker(dictionary, mid, marker_px, borderBits=1)
        padded = cv2.copyMakeBorder(marker, *(margin,) * 4, cv2.BORDER_CONSTANT, value=255)
        cam_marker = cam_from_hand @ hand_to_object @ object_to_marker(mid)
        rvec, _ = cv2.Rodrigues(cam_marker[:3, :3])
        pts, _ = cv2.projectPoints(
            marker_corners(MARKER), rvec, cam_marker[:3, 3], INTRINSICS.matrix, None
        )
        # Outer corners of the black square in the padded image (pixel-centre coordinates).
        lo, hi = margin - 0.5, margin + marker_px - 0.5
        src = np.array([[lo, lo], [hi, lo], [hi, hi], [lo, hi]], dtype=np.float32)
        # The quiet zone goes with the marker: map the padded image's own corners too.
        homography = cv2.getPerspectiveTransform(src, pts.reshape(4, 2).astype(np.float32))
        warped = cv2.warpPerspective(padded, homography, (WIDTH, HEIGHT), flags=cv2.INTER_LINEAR)
        mask = cv2.warpPerspective(
            np.full_like(padded, 255), homography, (WIDTH, HEIGHT), flags=cv2.INTER_NEAREST
        )
        image[mask > 0] = warped[mask > 0]
    return image


def write_camera_files(tmp_path, hand_to_object, frames, ids=(7,)):
    """A recorded MJPG video (``frames`` at 30 fps) of the markers ``ids`` of an object at
    ``hand_to_object``, with the intrinsics YAML and camera-to-hand JSON a real-hand script
    takes: ``(video, intrinsics, camera_to_hand)`` paths (skips when OpenCV cannot write
    MJPG)."""
    import json

    frame = cv2.cvtColor(render(hand_to_object, ids=ids), cv2.COLOR_GRAY2BGR)
    video = tmp_path / "camera.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 30, (WIDTH, HEIGHT))
    if not writer.isOpened():
        pytest.skip("this OpenCV build cannot write MJPG video")
    for _ in range(frames):
        writer.write(frame)
    writer.release()
    intrinsics = tmp_path / "camera.yaml"
    INTRINSICS.save_opencv_file(str(intrinsics))
    extrinsics = tmp_path / "camera_to_hand.json"
    extrinsics.write_text(json.dumps(CAMERA_TO_HAND.tolist()))
    return video, intrinsics, extrinsics


def setup(ids=(7, 3)):
    return ArucoSetup(
        intrinsics=INTRINSICS,
        marker_size=MARKER,
        markers={mid: MARKERS[mid] for mid in ids},
        camera_to_hand=CAMERA_TO_HAND,
        dictionary=DICT,
    )


def random_object_pose(rng):
    x = rng.uniform(0.005, 0.055)
    y = rng.uniform(0.06, 0.11)
    theta = rng.uniform(-math.pi, math.pi)
    return (x, y, theta), transform(rot_z(theta), [x, y, 0.0])


def angle_error(a, b):
    return abs(math.remainder(a - b, 2 * math.pi))


class FrameQueue:
    """A VideoCapture-like source: read() -> (ok, image); (False, None) when empty."""

    def __init__(self, frames=()):
        self.frames = list(frames)
        self.released = False

    def read(self):
        if self.frames:
            return True, self.frames.pop(0)
        return False, None

    def release(self):
        self.released = True


def test_poses_recovered_within_1mm_1deg(rng):
    cfg = setup(ids=(7,))
    worst_pos, worst_ang = 0.0, 0.0
    for _ in range(12):
        (x, y, theta), hand_obj = random_object_pose(rng)
        poses = estimate_object_poses(render(hand_obj), cfg)
        assert set(poses) == {7}
        pose = poses[7]
        worst_pos = max(worst_pos, math.hypot(pose.x - x, pose.y - y))
        worst_ang = max(worst_ang, angle_error(pose.theta, theta))
    assert worst_pos < 1e-3
    assert worst_ang < math.radians(1.0)


def test_full_3d_marker_pose_without_offset(rng):
    # flat_markers=False trusts the estimated tilt; with no marker-to-object lever arm
    # the tilt error does not move the position.
    cfg = ArucoSetup(INTRINSICS, MARKER, {7: np.eye(4)}, CAMERA_TO_HAND, DICT, flat_markers=False)
    for _ in range(4):
        _, hand_obj = random_object_pose(rng)
        hand_marker = hand_obj @ object_to_marker(7)
        pose = estimate_object_poses(render(hand_obj), cfg)[7]
        assert math.hypot(pose.x - hand_marker[0, 3], pose.y - hand_marker[1, 3]) < 1e-3
        yaw = math.atan2(hand_marker[1, 0], hand_marker[0, 0])
        assert angle_error(pose.theta, yaw) < math.radians(1.0)


def test_source_fuses_two_markers(rng):
    clock = SimClock()
    (x, y, theta), hand_obj = random_object_pose(rng)
    frames = FrameQueue([render(hand_obj, ids=(7, 3))])
    with ArucoPoseSource(frames, setup(), clock=clock) as source:
        assert isinstance(source, PoseSource)
        assert source.update()
        stamped = source.latest()
        assert stamped.stamp == 0.0
        assert math.hypot(stamped.pose.x - x, stamped.pose.y - y) < 1e-3
        assert angle_error(stamped.pose.theta, theta) < math.radians(1.0)
    assert frames.released


def test_frame_without_marker_gives_no_pose():
    empty = np.full((HEIGHT, WIDTH), 110, dtype=np.uint8)
    assert estimate_object_poses(empty, setup()) == {}
    with ArucoPoseSource(lambda: empty, setup(), clock=SimClock()) as source:
        assert not source.update()
        assert source.frames_without_pose == 1
        with pytest.raises(StaleFeedbackError, match="no object pose yet"):
            source.latest()


def test_unknown_marker_is_ignored(rng):
    _, hand_obj = random_object_pose(rng)
    image = render(hand_obj, ids=(3,))
    assert estimate_object_poses(image, setup(ids=(7,))) == {}


def test_colour_frames_are_accepted(rng):
    (x, y, _), hand_obj = random_object_pose(rng)
    for code in (cv2.COLOR_GRAY2BGR, cv2.COLOR_GRAY2BGRA):
        colour = cv2.cvtColor(render(hand_obj), code)
        pose = estimate_object_poses(colour, setup())[7]
        assert math.hypot(pose.x - x, pose.y - y) < 1e-3
    with pytest.raises(ConfigurationError, match="image must be"):
        estimate_object_poses(np.zeros((4, 4, 2), dtype=np.uint8), setup())


def test_camera_goes_stale(rng):
    clock = SimClock()
    _, hand_obj = random_object_pose(rng)
    frames = FrameQueue([render(hand_obj)])
    with ArucoPoseSource(frames, setup(), max_age=0.1, clock=clock) as source:
        assert source.update()
        clock.advance_to(0.05)
        assert source.latest().stamp == 0.0
        clock.advance_to(0.5)
        assert not source.update()  # the camera delivers nothing any more
        with pytest.raises(StaleFeedbackError, match="s old"):
            source.latest()
        assert source.latest(max_age=1.0).stamp == 0.0  # a looser caller still gets it
        for bad in (-1.0, "x"):  # as FakePoseSource.latest refuses them
            with pytest.raises(ConfigurationError, match="max_age"):
                source.latest(max_age=bad)


def test_background_thread_updates_and_stops(rng):
    _, hand_obj = random_object_pose(rng)
    image = render(hand_obj)
    got_frame = threading.Event()

    def frames():
        got_frame.set()
        return image

    source = ArucoPoseSource(frames, setup(), max_age=5.0)
    source.start()
    try:
        assert got_frame.wait(10.0)
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            try:
                source.latest()
                break
            except StaleFeedbackError:
                time.sleep(0.01)
        assert source.latest().pose is not None
    finally:
        source.close()
    source.close()
    assert source._thread is not None and not source._thread.is_alive()


def test_frame_source_error_is_reported_as_stale():
    def broken():
        raise OSError("camera unplugged")

    source = ArucoPoseSource(broken, setup())
    source.start()
    source._thread.join(timeout=10.0)
    with pytest.raises(StaleFeedbackError) as info:
        source.latest()
    assert isinstance(info.value.__cause__, OSError)
    source.close()


@pytest.mark.parametrize(
    "kwargs",
    [
        {"marker_size": 0.0},
        {"markers": {}},
        {"markers": {7: np.eye(3)}},
        {"markers": {7: np.diag([1.0, 1.0, -1.0, 1.0])}},
        {"camera_to_hand": 2 * np.eye(4)},
        {"dictionary": "4X4"},
    ],
    ids=["size", "no-markers", "shape", "reflection", "scaled", "dict-name"],
)
def test_setup_validation(kwargs):
    base = dict(intrinsics=INTRINSICS, marker_size=MARKER, markers={7: np.eye(4)})
    base.update(kwargs)
    with pytest.raises(ConfigurationError):
        ArucoSetup(**base)


def test_intrinsics_validation():
    with pytest.raises(ConfigurationError):
        CameraIntrinsics(np.eye(3) * -1)
    with pytest.raises(ConfigurationError):
        CameraIntrinsics.from_focal(800, 800, 320, 240, distortion=[0.1, 0.2, 0.3])
    with pytest.raises(ConfigurationError):
        check_transform("T", np.ones((4, 4)))


def test_unknown_dictionary_name():
    cfg = ArucoSetup(INTRINSICS, MARKER, {7: np.eye(4)}, dictionary="DICT_NOPE")
    with pytest.raises(ConfigurationError, match="DICT_NOPE"):
        ArucoPoseSource(lambda: None, cfg)


def distort(ideal, intrinsics, background=110):
    """Resample a pinhole rendering as the lens with ``intrinsics.distortion`` sees it."""
    us, vs = np.meshgrid(np.arange(WIDTH, dtype=np.float32), np.arange(HEIGHT, dtype=np.float32))
    pixels = np.stack([us.ravel(), vs.ravel()], axis=1).reshape(-1, 1, 2)
    ideal_at = cv2.undistortPoints(
        pixels, intrinsics.matrix, intrinsics.distortion, P=intrinsics.matrix
    ).reshape(HEIGHT, WIDTH, 2)
    return cv2.remap(
        ideal,
        ideal_at[..., 0].astype(np.float32),
        ideal_at[..., 1].astype(np.float32),
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=background,
    )


def hand_point_at_pixel(u, v):
    """Where the pinhole ray through pixel (u, v) meets the hand plane z = 0."""
    ray = CAMERA_TO_HAND[:3, :3] @ np.linalg.solve(INTRINSICS.matrix, [u, v, 1.0])
    origin = CAMERA_TO_HAND[:3, 3]
    point = origin - origin[2] / ray[2] * ray
    return float(point[0]), float(point[1])


def test_lens_distortion_is_corrected(rng):
    lens = CameraIntrinsics(INTRINSICS.matrix, [-0.35, 0.12, 0.0, 0.0, 0.0])
    with_lens = ArucoSetup(lens, MARKER, {7: MARKERS[7]}, CAMERA_TO_HAND, DICT)
    pinhole = ArucoSetup(INTRINSICS, MARKER, {7: MARKERS[7]}, CAMERA_TO_HAND, DICT)
    ignored, corrected = [], []
    for _ in range(5):
        # Out toward the image edges, where the lens bends most.
        angle = rng.uniform(-math.pi, math.pi)
        x, y = hand_point_at_pixel(320 + 190 * math.cos(angle), 240 + 130 * math.sin(angle))
        theta = rng.uniform(-math.pi, math.pi)
        hand_obj = transform(rot_z(theta), [x, y, 0.0])
        image = distort(render(hand_obj), lens)
        pose = estimate_object_poses(image, with_lens)[7]
        corrected.append(math.hypot(pose.x - x, pose.y - y))
        assert corrected[-1] < 1e-3
        assert angle_error(pose.theta, theta) < math.radians(1.0)
        naive = estimate_object_poses(image, pinhole)[7]
        ignored.append(math.hypot(naive.x - x, naive.y - y))
    # The coefficients are used: ignoring them is worse on average.
    assert np.mean(ignored) > 1.5 * np.mean(corrected)


def test_open_reads_a_video_file(tmp_path, rng):
    (x, y, theta), hand_obj = random_object_pose(rng)
    path = tmp_path / "frames.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30, (WIDTH, HEIGHT))
    if not writer.isOpened():
        pytest.skip("this OpenCV build cannot write MJPG video")
    frame = cv2.cvtColor(render(hand_obj), cv2.COLOR_GRAY2BGR)
    for _ in range(2):
        writer.write(frame)
    writer.release()
    clock = SimClock()
    with ArucoPoseSource.open(str(path), setup(), clock=clock, sleep=clock.sleep) as source:
        assert source.update()
        pose = source.latest().pose
        assert math.hypot(pose.x - x, pose.y - y) < 1e-3  # through JPEG compression
        assert source.update()
        assert not source.update()  # end of the video: no frame, no new pose


def write_video(path, frames, fps=30.0, size=(WIDTH, HEIGHT)):
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, size)
    if not writer.isOpened():
        pytest.skip("this OpenCV build cannot write MJPG video")
    for frame in frames:
        writer.write(frame)
    writer.release()
    return path


@pytest.mark.parametrize(("file_fps", "fps"), [(30.0, None), (10.0, None), (30.0, 60.0)])
def test_video_file_plays_at_its_frame_rate(tmp_path, file_fps, fps):
    """Each frame is handed out at its own time (or at ``fps``), not as fast as it decodes."""
    blank = np.zeros((48, 64, 3), np.uint8)
    path = write_video(tmp_path / "v.avi", [blank] * 12, file_fps, (64, 48))
    clock = SimClock()
    clock.advance_to(100.0)
    player = VideoFilePlayer(cv2.VideoCapture(str(path)), fps=fps, clock=clock, sleep=clock.sleep)
    times = []
    while player.read()[0]:
        times.append(clock.now - 100.0)
    player.release()
    rate = file_fps if fps is None else fps
    assert times == pytest.approx([k / rate for k in range(12)], abs=1e-9)
    assert player.ended and player.frames_read == 12


def test_video_file_in_real_time_with_the_camera_thread(tmp_path, rng):
    """Against the wall clock: 15 frames at 30 fps last half a second in the thread."""
    _, hand_obj = random_object_pose(rng)
    frame = cv2.cvtColor(render(hand_obj), cv2.COLOR_GRAY2BGR)
    path = write_video(tmp_path / "v.avi", [frame] * 15)
    start = time.monotonic()
    with ArucoPoseSource.open(str(path), setup()) as source:
        source.start()
        while source._thread.is_alive() and source.frames_seen < 16:
            time.sleep(0.01)
            if time.monotonic() - start > 10.0:
                break
        elapsed = time.monotonic() - start
        assert source.frames_seen >= 15
    assert elapsed >= 14 / 30 - 0.01  # never faster than the recording


def test_video_file_read_as_fast_as_it_decodes_on_request(tmp_path):
    blank = np.zeros((48, 64, 3), np.uint8)
    path = write_video(tmp_path / "v.avi", [blank] * 3, 30.0, (64, 48))

    def no_sleep(seconds):  # pragma: no cover - fails the test if called
        raise AssertionError("realtime=False must not wait")

    with ArucoPoseSource.open(
        str(path), setup(), realtime=False, clock=SimClock(), sleep=no_sleep
    ) as source:
        for _ in range(3):
            source.update()
        assert source.frames_seen == 3


def test_stale_pose_says_the_video_ended(tmp_path, rng):
    _, hand_obj = random_object_pose(rng)
    frame = cv2.cvtColor(render(hand_obj), cv2.COLOR_GRAY2BGR)
    path = write_video(tmp_path / "v.avi", [frame])
    clock = SimClock()
    with ArucoPoseSource.open(str(path), setup(), clock=clock, sleep=clock.sleep) as source:
        assert source.update() and not source.update()
        clock.advance(1.0)
        with pytest.raises(StaleFeedbackError, match="video file has ended"):
            source.latest(0.1)


def test_video_without_a_frame_rate_needs_fps():
    class NoRate:
        def get(self, prop):
            return 0.0

    with pytest.raises(ConfigurationError, match="fps"):
        VideoFilePlayer(NoRate())


def test_unreadable_video_file_is_named(tmp_path):
    path = tmp_path / "not-a-video.avi"
    path.write_bytes(b"this is not a video")
    with pytest.raises(DisconnectedError, match="video file .*not-a-video.avi"):
        ArucoPoseSource.open(str(path), setup())


def test_open_missing_camera(tmp_path):
    with pytest.raises(DisconnectedError, match="could not be opened"):
        ArucoPoseSource.open(str(tmp_path / "no-such-camera.avi"), setup())


@pytest.mark.parametrize("suffix", [".yaml", ".xml", ".json"])
def test_intrinsics_file_round_trip(tmp_path, suffix):
    lens = CameraIntrinsics.from_focal(812.5, 810.25, 319.5, 241.0, [-0.2, 0.05, 1e-3, -2e-3, 0.0])
    path = tmp_path / f"camera{suffix}"
    lens.save_opencv_file(str(path))
    back = CameraIntrinsics.from_opencv_file(str(path))
    np.testing.assert_allclose(back.matrix, lens.matrix)
    np.testing.assert_allclose(back.distortion, lens.distortion)
    with pytest.raises(ConfigurationError, match="needs matrices"):
        CameraIntrinsics.from_opencv_file(str(path), matrix_key="K")


def test_intrinsics_file_missing(tmp_path):
    with pytest.raises(ConfigurationError, match="cannot read"):
        CameraIntrinsics.from_opencv_file(str(tmp_path / "absent.yaml"))


def test_intrinsics_without_distortion_round_trip(tmp_path):
    path = tmp_path / "camera.yaml"
    INTRINSICS.save_opencv_file(str(path))
    back = CameraIntrinsics.from_opencv_file(str(path))
    np.testing.assert_allclose(back.matrix, INTRINSICS.matrix)
    assert not np.any(back.distortion)
