"""General, planar or pure rotation: the evidence and the verdict.

Weng et al.'s linear algorithm (1989, Section II) needs points off any one plane: on a plane
A^T A (2.10) has a null space of dimension > 1 and E is not determined; with T ~ 0 (step 4)
neither T-hat nor the depths exist.  Both cases make every correspondence obey one
homography ``x2 ~ H x1`` (calibrated), so the verdict compares a homography, fitted by the
same robust estimator as E (MAGSAC++, same threshold t, same seed), with E's inliers:

1. ``degenerate`` when neither model has ``min_num_inliers`` inliers: nothing is determined.
2. ``general`` when ``n_H / n_E <= max_h_inlier_ratio``, n_E = E's inliers, n_H = those of
   them within ``h_threshold_scale * t`` of H: E explains points that the homography cannot.
   For an E inlier (distance <= t to its epipolar line) the distance to H is about
   ``sqrt(d_E^2 + p^2)`` with p its parallax along the epipolar line relative to the
   homography's plane, so with the default scale 2 a point counts against the plane when
   its parallax exceeds ~sqrt(3) t: "the parallax supports" E.
3. Otherwise the homography explains (nearly) everything E does: the scene is a plane or the
   camera only rotated.  The homography's parallax decides which: the median, over the
   homography's inliers, of ``|pi(H x1) - pi(R_b x1)|`` in pixels, R_b the rotation that best
   aligns the rays x1 with H x1.  A pure rotation has H = R, hence no parallax; a plane seen
   from two centres has the parallax of the translation.  Below ``min_parallax_px`` the
   translation moves the points by less than the noise: ``pure_rotation``; else ``planar``.
   (pi(H x1) is the fitted homography's prediction, so this parallax carries no image noise.)

Why COLMAP's rule (TwoViewGeometry: the H/E inlier ratio, min_num_inliers = 15) rather than
Torr's GRIC (1998): GRIC needs the noise sigma before any motion is fitted (this pipeline
estimates sigma from the motion's residuals afterwards), and its robust cap (lambda_3 (r - d)
= 4 per point for H, in sigma^2) lets a homography absorb off-plane points cheaply: with E
costing ~1 + ln 4 per point and H ~2 per planar and 4 per off-plane point, GRIC prefers H
up to ~20 % off-plane points, exactly where the issue demands ``general``.  The inlier ratio
needs no sigma, only the robust threshold the user already gave.  Two changes to COLMAP's
version, both measured (tests/test_configuration.py, bench/README.md): n_H is counted among
E's inliers with the 2-dof-aware threshold above (with one threshold for a 1-dof and a 2-dof
distance, a plane's ratio fell to ~0.8 at sigma = 0.8 px, t = 1 px), and the default ratio
is 0.94 instead of 0.8 (planes and rotations measured >= 0.95 at sigma <= 0.8 px; scenes
with 20 % of their points off the plane <= 0.92).  COLMAP's own planar-vs-panoramic test
(the decomposed translation is exactly zero) fails under noise, hence the parallax test.

A wrong focal length makes a rotation look like a plane: with the calibration's focal off by
a factor, K0^-1 H_px K0 is not a rotation and its parallax is that of a translation.  So when
the verdict would be ``planar``, the focal length f that makes H a rotation is solved for
(motion/self_calibration.py) and the parallax recomputed in that focal's coordinates: when it
falls below ``min_parallax_px`` the scene is ``pure_rotation`` "if f ~ X px", and when X
differs from the calibration's focal by more than ``max_focal_error`` (relative) the evidence
says ``focal_mismatch``: the calibration, not the scene, is what is wrong.

``near_planar``: classify's verdict for a ratio in (near_planar_ratio, max_h_inlier_ratio] is
``general``; estimation.estimate then fits both models and keeps the general one only when
its own evidence holds (linear vs refined within their sigma, no point behind a camera, a
determined covariance, no rotation under another focal), else reports the homography's motion
as ``near_planar`` (flagged; exit 3).
"""

from dataclasses import asdict, dataclass

import numpy as np

from .errors import InputError
from .motion.homography import project, rotation_from_bearings, transfer_residuals
from .motion.linalg import check_correspondences, homogeneous
from .motion.self_calibration import focal_for_rotation, homography_parallax, off_axis_rotation_deg

CONFIGURATIONS = ("general", "planar", "pure_rotation", "near_planar", "degenerate")


@dataclass(frozen=True)
class ConfigurationOptions:
    """Thresholds of the verdict (RunOptions fields in the pipeline).

    max_h_inlier_ratio: ``n_H / n_E`` above which the scene is planar or a pure rotation
      (COLMAP's max_H_inlier_ratio, 0.8 there; see the module docstring for 0.94).
    min_parallax_px: median homography parallax (pixels) below which it is a pure rotation.
    min_num_inliers: fewer inliers than this for both E and H: ``degenerate`` (COLMAP's).
    h_threshold_scale: an E inlier is a homography inlier within ``h_threshold_scale`` times
      the E threshold (the homography's distance has 2 degrees of freedom, the epipolar one
      1): with 2, a noisy point on the plane passes unless its along-line noise exceeds
      sqrt(3) t, so a plane's ratio stays ~1 up to sigma ~ t (module docstring).
    confidence: MAGSAC++ confidence of the homography fit (as essential_inliers').
    max_focal_error: relative difference between the calibration's focal and the one that
      makes the homography a rotation above which the calibration is called wrong, when
      the rotation turns by min_focal_rotation_deg off the optical axis; a focal more than
      max_focal_factor times or less than 1/max_focal_factor times the calibration's is not
      considered (a plane seen from two sides is a "rotation" under a focal of a few px).
    near_planar_ratio: lower end of the ratio band (near_planar_ratio, max_h_inlier_ratio]
      where both models are fitted and the general one must prove itself (estimation.py).
    """

    max_h_inlier_ratio: float = 0.94
    h_threshold_scale: float = 2.0
    min_parallax_px: float = 1.0
    min_num_inliers: int = 15
    confidence: float = 0.9999
    max_focal_error: float = 0.1
    near_planar_ratio: float = 0.8
    min_focal_rotation_deg: float = 3.0
    max_focal_factor: float = 3.0

    def __post_init__(self):
        if not 0.0 < self.max_h_inlier_ratio <= 1.0:
            raise InputError(f"max_h_inlier_ratio must be in (0, 1], got {self.max_h_inlier_ratio}")
        if not self.min_parallax_px >= 0.0:
            raise InputError(f"min_parallax_px must be >= 0, got {self.min_parallax_px}")
        if self.min_num_inliers < 4:
            raise InputError(f"min_num_inliers must be at least 4, got {self.min_num_inliers}")


@dataclass(frozen=True)
class ConfigurationEvidence:
    """The verdict and what it rests on.

    configuration: one of CONFIGURATIONS.
    H (3, 3) or None: calibrated homography, ``X2 ~ H X1`` (None when MAGSAC found none).
    homography_inliers (N,) bool: E inliers within h_threshold_scale * t of H (the points the
      planar and rotation solvers use; all points within it when E has fewer than
      min_num_inliers); n_E_inliers, n_H_inliers; h_e_ratio = n_H / n_E (inf when n_E = 0).
    homography_parallax_px: median |pi(H x1) - pi(R_b x1)| over the H inliers (the verdict's
      parallax; NaN without H).
    median_parallax_px: median |x2 - pi(R_e x1)| over the E inliers, R_e the best rotation of
      their rays: the rotation-compensated flow, noise included (for the report).
    threshold_px, focal_px: the inlier threshold used and the focal length converting it.
    options: the ConfigurationOptions applied.
    focal_for_rotation_px: the focal length that makes H a rotation (self_calibration.py;
      NaN when not determined or not asked: general scenes); rotation_parallax_px: the
      homography parallax in that focal's coordinates; rotation_spread: s1 / s3 - 1 of H's
      singular values under the calibration (0 for a rotation); focal_mismatch: the scene is a
      rotation only with a focal more than max_focal_error away from the calibration's.
    homography_configuration: what the homography alone says ("planar", "pure_rotation"; None
      without one of min_num_inliers inliers), whatever the ratio: the model the
      ``near_planar`` case falls back on (estimation.py); near_planar_reason: why the
      general model was not taken there ("" otherwise).
    """

    configuration: str
    H: "np.ndarray | None"
    homography_inliers: np.ndarray
    n_E_inliers: int
    n_H_inliers: int
    h_e_ratio: float
    homography_parallax_px: float
    median_parallax_px: float
    threshold_px: float
    focal_px: float
    options: ConfigurationOptions
    focal_for_rotation_px: float = float("nan")
    rotation_parallax_px: float = float("nan")
    rotation_spread: float = float("nan")
    focal_mismatch: bool = False
    homography_configuration: "str | None" = None
    near_planar_reason: str = ""

    def to_dict(self) -> dict:
        """The evidence as report.json's ``configuration`` object (JSON types; no masks)."""
        nan = lambda v: None if not np.isfinite(v) else float(v)
        return {"configuration": self.configuration,
                "n_E_inliers": self.n_E_inliers, "n_H_inliers": self.n_H_inliers,
                "h_e_ratio": nan(self.h_e_ratio),
                "homography_parallax_px": nan(self.homography_parallax_px),
                "median_parallax_px": nan(self.median_parallax_px),
                "threshold_px": self.threshold_px, "focal_px": self.focal_px,
                "focal_for_rotation_px": nan(self.focal_for_rotation_px),
                "rotation_parallax_px": nan(self.rotation_parallax_px),
                "rotation_spread": nan(self.rotation_spread),
                "focal_mismatch": self.focal_mismatch,
                "homography_configuration": self.homography_configuration,
                "near_planar_reason": self.near_planar_reason,
                "H": None if self.H is None else self.H.tolist(),
                "options": asdict(self.options)}


def describe(evidence: dict) -> str:
    """One line for the text report from the evidence's ``to_dict()``: the verdict and the
    numbers it rests on."""
    e, o = evidence, evidence["options"]
    ratio, par = e["h_e_ratio"], e["homography_parallax_px"]
    cmp_ratio = ">" if ratio is not None and ratio > o["max_h_inlier_ratio"] else "<="
    text = (f"{e['configuration']} (H inliers among E's {e['n_H_inliers']}/{e['n_E_inliers']} = "
            + ("n/a" if ratio is None else f"{ratio:.3f}") + f" {cmp_ratio} {o['max_h_inlier_ratio']}")
    if e["configuration"] in ("planar", "pure_rotation", "near_planar") and par is not None:
        cmp_par = ">=" if par >= o["min_parallax_px"] else "<"
        text += f"; homography parallax {par:.2f} px {cmp_par} {o['min_parallax_px']}"
    if e.get("focal_mismatch"):
        text += (f"; a rotation if f ~ {e['focal_for_rotation_px']:.0f} px, the calibration says "
                 f"{e['focal_px']:.0f} px")
    if e["configuration"] == "degenerate":
        text += f"; fewer than {o['min_num_inliers']} inliers"
    flow = e["median_parallax_px"]
    return text + ("" if flow is None else f"; rotation-compensated flow {flow:.1f} px") + ")"


def homography_distances(x1_n: np.ndarray, x2_n: np.ndarray, H: np.ndarray) -> np.ndarray:
    """Per-point distance (N,) of the correspondences (N, 2) to the homography H (3, 3), focal
    units: ``sqrt((|r_fwd|^2 + |r_bwd|^2) / 4)`` of the symmetric transfer residuals, which
    for noise sigma in both images is ~ sigma * chi_2 (like the 1-dof Sampson distance of E
    is ~ sigma * chi_1)."""
    r = transfer_residuals(homogeneous(x1_n), homogeneous(x2_n), H)
    return np.sqrt(np.sum(r ** 2, axis=1) / 4.0)


def fit_homography(x1_n: np.ndarray, x2_n: np.ndarray, threshold_n: float, focal_px: float,
                   seed: int = 0, confidence: float = 0.9999) -> np.ndarray | None:
    """MAGSAC++ homography of calibrated correspondences (N, 2), then one least-squares refit
    on the points within ``threshold_n`` of it.  MAGSAC runs in pixel-scaled coordinates
    (``x_n * focal_px``): in focal units (thresholds ~1e-3) OpenCV's USAC homography loses
    most inliers.  -> H (3, 3) calibrated (``X2 ~ H X1``) or None."""
    import cv2
    if len(x1_n) < 4:
        return None
    cv2.setRNGSeed(int(seed))
    S = np.diag([focal_px, focal_px, 1.0])
    Hp, mask = cv2.findHomography(x1_n * focal_px, x2_n * focal_px, cv2.USAC_MAGSAC,
                                  float(threshold_n * focal_px), confidence=confidence)
    if Hp is None or not np.isfinite(Hp).all() or abs(np.linalg.det(Hp)) < 1e-12:
        return None
    H = np.linalg.inv(S) @ Hp @ S
    inl = homography_distances(x1_n, x2_n, H) <= threshold_n
    if inl.sum() >= 8:
        Hp, _ = cv2.findHomography(x1_n[inl] * focal_px, x2_n[inl] * focal_px, 0)
        if Hp is not None and np.isfinite(Hp).all() and abs(np.linalg.det(Hp)) > 1e-12:
            H = np.linalg.inv(S) @ Hp @ S
    return H / np.linalg.norm(H)


def rotation_compensated_parallax(x1_n: np.ndarray, x2_n: np.ndarray,
                                  focal_px: float) -> float:
    """Median |x2 - pi(R_b x1)| in pixels, R_b the best rotation of the rays.  -> float."""
    if len(x1_n) < 2:
        return float("nan")
    Rb = rotation_from_bearings(x1_n, x2_n)
    return float(np.median(np.linalg.norm(x2_n - project(homogeneous(x1_n), Rb), axis=1)) * focal_px)


def classify(x1_n: np.ndarray, x2_n: np.ndarray, essential_inlier_mask: np.ndarray,
             threshold_n: float, focal_px: float, seed: int = 0,
             options: ConfigurationOptions = ConfigurationOptions()) -> ConfigurationEvidence:
    """Decide general / planar / pure_rotation / degenerate (module docstring).

    x1_n, x2_n: (N, 2) calibrated correspondences, all of them (those E was fitted to);
    essential_inlier_mask: (N,) bool, E's MAGSAC++ inliers; threshold_n: the inlier threshold
    in focal units (the one E used); focal_px: focal length converting it to pixels.
    """
    x1, x2 = check_correspondences(x1_n, x2_n, min_points=1)
    e_mask = np.asarray(essential_inlier_mask, bool)
    if e_mask.shape != (len(x1),):
        raise InputError(f"essential_inlier_mask must have shape ({len(x1)},), got {e_mask.shape}")
    if not (threshold_n > 0 and focal_px > 0):
        raise InputError("threshold_n and focal_px must be positive")
    H = fit_homography(x1, x2, threshold_n, focal_px, seed, options.confidence)
    if H is None:
        h_mask = np.zeros(len(x1), bool)
    else:
        h_mask = homography_distances(x1, x2, H) <= options.h_threshold_scale * threshold_n
    n_e = int(e_mask.sum())
    if n_e >= options.min_num_inliers:      # else E failed: H's own inliers stand alone
        h_mask &= e_mask
    n_h = int(h_mask.sum())
    ratio = n_h / n_e if n_e else (np.inf if n_h else np.nan)
    h_par = homography_parallax(x1[h_mask], H, focal_px) if H is not None and n_h else np.nan
    par = rotation_compensated_parallax(x1[e_mask], x2[e_mask], focal_px)
    kind, rot, mismatch = (homography_kind(x1[h_mask], H, h_par, focal_px, options)
                           if H is not None and n_h >= options.min_num_inliers
                           else (None, (np.nan, np.nan, np.nan), False))
    if max(n_e, n_h) < options.min_num_inliers:
        verdict = "degenerate"
    elif kind is None or ratio <= options.max_h_inlier_ratio:
        verdict = "general"
    else:
        verdict = kind
    return ConfigurationEvidence(configuration=verdict, H=H, homography_inliers=h_mask,
                                 n_E_inliers=n_e, n_H_inliers=n_h, h_e_ratio=float(ratio),
                                 homography_parallax_px=float(h_par), median_parallax_px=par,
                                 threshold_px=float(threshold_n * focal_px),
                                 focal_px=float(focal_px), options=options,
                                 focal_for_rotation_px=rot[0], rotation_parallax_px=rot[1],
                                 rotation_spread=rot[2], focal_mismatch=bool(mismatch),
                                 homography_configuration=kind)


def homography_kind(x1_n: np.ndarray, H: np.ndarray, parallax_px: float, focal_px: float,
                    options: ConfigurationOptions) -> tuple[str, tuple, bool]:
    """What the homography H (3, 3) of the points x1_n (N, 2) says, parallax_px its parallax
    under the calibration: "pure_rotation" when that parallax, or the parallax under the
    focal that makes H a rotation, is below min_parallax_px, else "planar"; and whether the
    calibration's focal is wrong: off by more than max_focal_error from that focal, under
    which the parallax is smaller.  The focal that makes H a rotation counts only with a
    rotation of at least min_focal_rotation_deg off the optical axis: about the axis itself the
    focal is not determined, and a sideways translation before a fronto-parallel plane is a
    rotation under some shorter focal (a rendered room, 1.3 deg off axis, f 0.53x: called a
    rotation, 1.5 deg wrong; bench/README.md).
    -> (kind, focal_for_rotation's (focal_px, parallax_px, spread), focal_mismatch)."""
    rot = focal_for_rotation(x1_n, H, focal_px)
    plausible = (1.0 / options.max_focal_factor <= rot[0] / focal_px <= options.max_focal_factor
                 and off_axis_rotation_deg(H, rot[0] / focal_px) >= options.min_focal_rotation_deg)
    by_focal = plausible and rot[1] < options.min_parallax_px
    rotation = parallax_px < options.min_parallax_px or by_focal
    mismatch = bool(by_focal and rot[1] < parallax_px
                    and abs(rot[0] / focal_px - 1.0) > options.max_focal_error)
    return ("pure_rotation" if rotation else "planar"), rot, mismatch

