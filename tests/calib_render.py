"""Synthetic calibration views: a planar board texture rendered through a known camera
(pinhole with Brown distortion, or fisheye) from known poses, per pixel (each pixel's ray is
intersected with the board plane, 2x2 supersampled), plus poses that look at the board."""

import numpy as np


def look_poses(rng, n, distance, centre, tilt_deg=35.0, spread=0.35):
    """n (rvec (3,), tvec (3,)) poses (board -> camera: X_cam = R X_board + t) with the board
    point ``centre`` (3,) at ``distance`` along a direction up to ``spread`` (tan) off the axis,
    the board tilted by up to tilt_deg about a random in-plane axis."""
    import cv2
    poses = []
    for _ in range(n):
        a = rng.uniform(-1, 1, 2)
        axis = np.array([a[1], -a[0], 0.0])
        ang = np.radians(tilt_deg) * rng.uniform(0.3, 1.0)
        R = cv2.Rodrigues(axis / np.linalg.norm(axis) * ang)[0]
        R = R @ cv2.Rodrigues(np.array([0, 0, rng.uniform(-0.3, 0.3)]))[0]
        d = np.array([*(spread * rng.uniform(-1, 1, 2)), 1.0])
        t = distance * rng.uniform(0.85, 1.15) * d / np.linalg.norm(d) - R @ centre
        poses.append((cv2.Rodrigues(R)[0].ravel(), t))
    return poses


def undistort_px(x_px, K, dist, model):
    """Pixels (N, 2) -> pinhole-normalised (N, 2), by OpenCV directly (not the code under test)."""
    import cv2
    x = np.ascontiguousarray(x_px, np.float64).reshape(-1, 1, 2)
    crit = (3, 50, 1e-10)
    if model == "fisheye":
        return cv2.fisheye.undistortPoints(x, K, dist, criteria=crit).reshape(-1, 2)
    eye = np.eye(3)
    return cv2.undistortPoints(x, K, dist, None, eye, eye, crit).reshape(-1, 2)


_RAYS = {}


def pixel_rays(K, dist, model, size):
    """Pinhole-normalised rays (4 w h, 2) of the 2x2 supersampled pixel grid, by undistort_px:
    they depend on the camera alone, not the pose, so they are computed once per camera (the
    undistortion of 1.2 M points is most of a render)."""
    key = (np.asarray(K, float).tobytes(), np.asarray(dist, float).tobytes(), model, tuple(size))
    if key not in _RAYS:
        w, h = size
        u, v = np.meshgrid((np.arange(2 * w) + 0.5) / 2 - 0.5, (np.arange(2 * h) + 0.5) / 2 - 0.5)
        _RAYS[key] = undistort_px(np.column_stack([u.ravel(), v.ravel()]), K, dist, model)
    return _RAYS[key]


def render(texture, texel_per_unit, origin_texel, K, dist, model, rvec, tvec, size, rng,
           noise=2.0, background=110):
    """Grey image (h, w) uint8 of the board texture (H, W) uint8 whose board point (x, y, 0) is
    at texel origin_texel + texel_per_unit (x, y), seen from pose (rvec, tvec)."""
    import cv2
    w, h = size
    xn = pixel_rays(K, dist, model, size)
    R = cv2.Rodrigues(np.asarray(rvec, float))[0]
    H = np.column_stack([R[:, 0], R[:, 1], tvec])
    Hi = np.linalg.inv(H)           # board (x, y, 1) ~ H^-1 ray: one product, not 1.2 M solves
    b = xn @ Hi[:, :2].T + Hi[:, 2]
    front = b[:, 2] > 1e-9
    with np.errstate(divide="ignore", invalid="ignore"):
        bx = np.where(front, b[:, 0] / b[:, 2], -1e6)
        by = np.where(front, b[:, 1] / b[:, 2], -1e6)
    mx = (origin_texel[0] + texel_per_unit * bx).reshape(2 * h, 2 * w).astype(np.float32)
    my = (origin_texel[1] + texel_per_unit * by).reshape(2 * h, 2 * w).astype(np.float32)
    big = cv2.remap(texture, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                    borderValue=background)
    img = cv2.resize(big, (w, h), interpolation=cv2.INTER_AREA).astype(float)
    img += rng.normal(0, noise, img.shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def chessboard_texture(cols, rows, px=60, margin=1):
    """Chessboard of (cols + 1) x (rows + 1) squares of px texels (inner corners cols x rows)
    on a white margin of ``margin`` squares.  Returns (texture, texel_per_unit, origin) with
    board units = squares and the board point (0, 0) at the first inner corner (OpenCV's)."""
    nx, ny = cols + 1, rows + 1
    tex = np.full(((ny + 2 * margin) * px, (nx + 2 * margin) * px), 255, np.uint8)
    for j in range(ny):
        for i in range(nx):
            if (i + j) % 2 == 0:
                y0, x0 = (j + margin) * px, (i + margin) * px
                tex[y0:y0 + px, x0:x0 + px] = 0
    origin = ((margin + 1) * px - 0.5, (margin + 1) * px - 0.5)
    return tex, float(px), origin


def inside_poses(rng, n, outline, K, dist, model, size, distance, centre, tries=200, **kw):
    """n poses from :func:`look_poses` whose board ``outline`` (M, 3) projects inside the image
    (size (w, h), 10 px in), so a chessboard detector sees the whole board."""
    import cv2
    w, h = size
    out = []
    for rvec, tvec in look_poses(rng, tries, distance, centre, **kw):
        if model == "fisheye":
            p = cv2.fisheye.projectPoints(outline.reshape(-1, 1, 3), rvec, tvec, K, dist)[0]
        else:
            p = cv2.projectPoints(outline, rvec, tvec, K, dist)[0]
        p = p.reshape(-1, 2)
        if (p > 10).all() and (p[:, 0] < w - 10).all() and (p[:, 1] < h - 10).all():
            out.append((rvec, tvec))
            if len(out) == n:
                return out
    raise ValueError("too few poses see the whole board")
