"""Seeded generators of the fuzz cases of test_fuzz_inputs.py: malformed calibration files
(emitted as OpenCV YAML, XML and JSON) and broken or odd images.  No files are checked in:
every case comes from the bundled calibration and images and one seed."""

import json
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples" / "fountain-P11"
CALIB = ROOT / "calib" / "fountain-P11.yaml"
SEED = 20261213
SIZE = (384, 256)


class Mat:
    """An OpenCV ``!!opencv-matrix`` (rows, cols, data) for the emitters."""

    def __init__(self, rows, cols, data, dt="d"):
        self.rows, self.cols, self.data, self.dt = rows, cols, list(data), dt


def base_values():
    """The bundled calibration (1536x1024; the images are a uniform resize of it)."""
    K = [1379.74, 0.0, 760.095, 0.0, 1382.08, 503.155, 0.0, 0.0, 1.0]
    return {"image_width": 1536, "image_height": 1024, "camera_matrix": Mat(3, 3, K),
            "distortion_coefficients": Mat(5, 1, [0.0] * 5)}


def _num(v):
    if isinstance(v, float) and not np.isfinite(v):
        return ".nan" if v != v else (".inf" if v > 0 else "-.inf")
    return repr(v)


def _yaml_value(v, indent="   "):
    if isinstance(v, Mat):
        return (f"!!opencv-matrix\n{indent}rows: {v.rows}\n{indent}cols: {v.cols}\n{indent}dt: {v.dt}\n"
                f"{indent}data: [ {', '.join(_yaml_value(x) for x in v.data)} ]")
    if isinstance(v, list):
        return "[ " + ", ".join(_yaml_value(x) for x in v) + " ]"
    if isinstance(v, str):
        return json.dumps(v)
    return _num(v)


def to_yaml(values):
    return "%YAML:1.0\n---\n" + "".join(f"{k}: {_yaml_value(v)}\n" for k, v in values.items())


def _xml_value(v):
    if isinstance(v, Mat):
        return (f"<rows>{v.rows}</rows><cols>{v.cols}</cols><dt>{v.dt}</dt>"
                f"<data>{' '.join(_xml_value(x) for x in v.data)}</data>")
    if isinstance(v, list):
        return " ".join(_xml_value(x) for x in v)
    return f'"{v}"' if isinstance(v, str) else _num(v)


def to_xml(values):
    body = "".join(f'<{k}{" type_id=&quot;opencv-matrix&quot;" if isinstance(v, Mat) else ""}>'
                   f"{_xml_value(v)}</{k}>\n" for k, v in values.items()).replace("&quot;", '"')
    return f'<?xml version="1.0"?>\n<opencv_storage>\n{body}</opencv_storage>\n'


def _json_value(v):
    if isinstance(v, Mat):
        if v.rows * v.cols == len(v.data) and v.cols > 1:
            return [v.data[i * v.cols:(i + 1) * v.cols] for i in range(v.rows)]
        return {"rows": v.rows, "cols": v.cols, "data": v.data}
    return v


def to_json(values):
    return json.dumps({k: _json_value(v) for k, v in values.items()}, indent=1)


EMIT = {"yaml": (to_yaml, ".yaml"), "xml": (to_xml, ".xml"), "json": (to_json, ".json")}


@dataclass(frozen=True)
class CalibCase:
    id: str
    suffix: str
    data: bytes
    expect: str           # "bad": exit 2 naming the file; "ok": exit 0 or 3; "any": 0, 2 or 3
    message: str = ""     # expected in the error (or warning) line


def _with(**changes):
    v = base_values()
    for k, x in changes.items():
        if x is None:
            v.pop(k)
        else:
            v[k] = x
    return v


def _K(**at):
    K = base_values()["camera_matrix"].data
    for i, x in at.items():
        K[int(i[1:])] = x
    return Mat(3, 3, K)


def calibration_cases():
    rng = np.random.default_rng(SEED)
    cases = []

    def add(id, values, expect, message="", fmts=("yaml", "xml", "json")):
        for f in fmts:
            emit, suffix = EMIT[f]
            cases.append(CalibCase(f"{id}-{f}", suffix, emit(values).encode(), expect, message))

    # missing, renamed and older keys
    for key in ("camera_matrix", "image_width", "image_height"):
        add(f"missing-{key}", _with(**{key: None}), "bad", f"missing key '{key}'")
    add("missing-distortion", _with(distortion_coefficients=None), "ok", "assuming no lens distortion")
    v = base_values()
    v["cameraMatrix"] = v.pop("camera_matrix")
    add("renamed-camera_matrix", v, "bad", "missing key 'camera_matrix'", ("yaml", "json"))
    v = base_values()
    v["img_width"] = v.pop("image_width")
    add("renamed-image_width", v, "bad", "missing key 'image_width'", ("xml", "json"))
    v = {{"camera_matrix": "Camera_Matrix", "distortion_coefficients": "Distortion_Coefficients",
          "image_width": "image_Width", "image_height": "image_Height"}[k]: x
         for k, x in base_values().items()}
    add("old-keys", v, "ok", fmts=("yaml",))
    # non-finite, zero and negative focal lengths; principal point; last row; skew
    for name, x in (("nan", float("nan")), ("inf", float("inf")), ("zero", 0.0),
                    ("negative", -float(rng.uniform(1, 2000)))):
        i = int(rng.choice([0, 4]))
        add(f"focal-{name}", _with(camera_matrix=_K(**{f"k{i}": x})), "bad", "", ("yaml", "json"))
    add("focal-huge", _with(camera_matrix=_K(k0=1e300, k4=1e300)), "bad", "focal", ("xml",))
    add("focal-tiny", _with(camera_matrix=_K(k0=1e-300)), "bad", "focal", ("json",))
    add("cx-far-outside", _with(camera_matrix=_K(k2=float(rng.uniform(3, 10)) * 1536)), "bad",
        "principal point", ("yaml", "json"))
    add("cy-negative", _with(camera_matrix=_K(k5=-float(rng.uniform(1, 5)) * 1024)), "bad",
        "principal point", ("xml",))
    add("K22-zero", _with(camera_matrix=_K(k8=0.0)), "bad", "camera_matrix", ("yaml",))
    add("K10-nonzero", _with(camera_matrix=_K(k3=3.0)), "bad", "camera_matrix", ("json",))
    add("skew", _with(camera_matrix=_K(k1=25.0)), "bad", "skew", ("yaml",))
    # wrong shapes and rows x cols that disagree with the data
    K9 = base_values()["camera_matrix"].data
    for r, c, n in ((2, 3, 6), (3, 4, 12), (1, 9, 9), (9, 1, 9)):
        add(f"K-{r}x{c}", _with(camera_matrix=Mat(r, c, (K9 * 2)[:n])), "bad", "3x3", ("yaml", "json"))
    add("K-rows-cols-disagree", _with(camera_matrix=Mat(3, 3, K9[:8])), "bad", "8 values", ("yaml", "xml"))
    add("K-rows-4-data-9", _with(camera_matrix=Mat(4, 3, K9)), "bad", "9 values", ("yaml",))
    add("K-scalar", _with(camera_matrix=1000.0), "bad", "3x3", ("yaml", "json"))
    add("K-string", _with(camera_matrix="fx fy cx cy"), "bad", "camera_matrix", ("yaml", "json"))
    add("K-nested-3x3", _with(camera_matrix=[K9[0:3], K9[3:6], K9[6:9]]), "ok", fmts=("yaml",))
    add("K-ragged", _with(camera_matrix=[K9[0:3], K9[3:5], K9[6:9]]), "bad", "camera_matrix", ("json",))
    add("K-bad-dt", _with(camera_matrix=Mat(3, 3, K9, dt="q")), "any", fmts=("yaml",))
    # distortion: lengths OpenCV refuses, non-finite values, non-invertible models
    for n in (1, 3, 6, 15):
        add(f"dist-length-{n}", _with(distortion_coefficients=Mat(n, 1, [0.0] * n)), "bad",
            "OpenCV accepts", ("yaml", "json") if n % 2 else ("xml",))
    add("dist-empty-list", _with(distortion_coefficients=[]), "ok", fmts=("json",))
    add("dist-3x3", _with(distortion_coefficients=Mat(3, 3, [0.0] * 9)), "bad", "vector", ("yaml",))
    for name, x in (("nan", float("nan")), ("inf", float("-inf"))):
        d = [0.0] * 5
        d[int(rng.integers(5))] = x
        add(f"dist-{name}", _with(distortion_coefficients=Mat(5, 1, d)), "bad", "non-finite",
            ("yaml", "json"))
    add("dist-k1-50", _with(distortion_coefficients=Mat(5, 1, [50.0, 0, 0, 0, 0])), "bad",
        "k1=50", ("yaml", "json"))
    add("dist-k1-minus1", _with(distortion_coefficients=Mat(5, 1, [-1.0, 0, 0, 0, 0])), "bad",
        "k1=-1", ("yaml",))
    add("dist-random-large", _with(distortion_coefficients=Mat(
        8, 1, [float(x) for x in rng.normal(0, 20, 8)])), "bad", "distortion", ("xml",))
    add("dist-string", _with(distortion_coefficients="none"), "bad", "distortion", ("yaml", "json"))
    # image size
    for name, x in (("zero", 0), ("negative", -int(rng.integers(1, 5000))), ("inf", float("inf")),
                    ("nan", float("nan")), ("fraction", 1536.5), ("huge", 10 ** 12),
                    ("string", "1536"), ("list", [1536])):
        add(f"width-{name}", _with(image_width=x), "bad", "image_width",
            ("yaml", "json") if name not in ("list",) else ("json",))
    add("height-zero", _with(image_height=0), "bad", "image_height", ("xml",))
    add("height-bool", _with(image_height=True), "bad", "image_height", ("json",))
    add("size-not-the-images", _with(image_width=1000), "bad", "uniform resize", ("yaml",))
    # JSON types and structure
    for name, text in (("top-list", "[1, 2, 3]"), ("top-string", '"calibration"'), ("top-null", "null"),
                       ("nulls", json.dumps({k: None for k in base_values()})),
                       ("deep-nesting", '{"camera_matrix": ' + "[" * 100_000 + "]" * 100_000 + "}"),
                       ("trailing-comma", '{"a": 1,}')):
        cases.append(CalibCase(f"json-{name}", ".json", text.encode(), "bad"))
    # files that are not calibrations at all
    for name, data in (("empty", b""), ("whitespace", b" \n\t\n"), ("header-only", b"%YAML:1.0\n---\n"),
                       ("random-bytes", rng.bytes(512)), ("nul-bytes", b"\0" * 256),
                       ("deep-yaml", b"%YAML:1.0\nx: " + b"[" * 5000 + b"]" * 5000 + b"\n"),
                       ("xml-unclosed", to_xml(base_values()).encode()[:-20] + b"<camera_matrix>"),
                       ("xml-wrong-root", to_xml(base_values()).replace("opencv_storage", "storage").encode())):
        cases.append(CalibCase(f"file-{name}", ".xml" if name.startswith("xml") else ".yaml", data, "bad"))
    # truncations and byte flips of each format
    for f, (emit, suffix) in EMIT.items():
        text = emit(base_values()).encode()
        for cut in sorted(rng.integers(1, len(text) - 2, 4)):
            cases.append(CalibCase(f"truncated-{f}-at-{cut}", suffix, text[:cut], "any"))
        for k in range(4):
            b = bytearray(text)
            for i in rng.integers(0, len(b), int(rng.integers(1, 4))):
                b[i] ^= int(rng.integers(1, 256))
            cases.append(CalibCase(f"flipped-{f}-{k}", suffix, bytes(b), "any"))
    return cases


CALIB_CASES = calibration_cases()

def png_bomb(path, w=36000, h=24000):
    """A PNG whose header declares w x h RGB pixels, with a few kB of (truncated) data."""
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    raw = zlib.compress(b"\0" * 200_000)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
                     + chunk(b"IDAT", raw) + chunk(b"IEND", b""))


def jpeg_bomb(path, src):
    """A valid small JPEG whose SOF0 header is rewritten to declare 60000x60000 pixels."""
    b = bytearray(src.read_bytes())
    i = b.find(b"\xff\xc0")
    b[i + 5:i + 9] = struct.pack(">HH", 60000, 60000)
    path.write_bytes(bytes(b))


def image_cases():
    """(id, suffix, make(img_path, small_bgr, jpg_bytes, rng, dst), expect)."""
    import cv2
    from PIL import Image

    def encoded(img, ext, params=()):
        ok, buf = cv2.imencode(ext, img, list(params))
        return buf.tobytes()

    def truncated(ext, frac):
        def make(bgr, rng, dst):
            data = encoded(bgr, ext)
            dst.write_bytes(data[:max(1, int(len(data) * frac))])
        return make

    def pil(mode, ext, convert=None, **kw):
        def make(bgr, rng, dst):
            im = Image.fromarray(bgr[:, :, ::-1])
            im = convert(im) if convert else im.convert(mode)
            im.save(dst, **kw)
        return make

    def sixteen(grey):
        def make(bgr, rng, dst):
            a = bgr[:, :, 0] if grey else bgr
            cv2.imwrite(str(dst), a.astype(np.uint16) * 257 + rng.integers(0, 257, a.shape).astype(np.uint16))
        return make

    def resized(w, h):
        return lambda bgr, rng, dst: cv2.imwrite(str(dst), cv2.resize(bgr, (w, h)))

    rng = np.random.default_rng(SEED + 1)
    cases = []
    for frac in sorted(rng.uniform(0.02, 0.995, 4)):
        cases.append((f"truncated-jpg-{frac:.3f}", ".jpg", truncated(".jpg", frac), "bad"))
    for ext in (".png", ".tif", ".bmp", ".webp", ".ppm"):
        frac = float(rng.uniform(0.3, 0.97))
        cases.append((f"truncated-{ext[1:]}-{frac:.3f}", ext, truncated(ext, frac), "bad"))
    cases += [
        ("random-bytes-jpg", ".jpg", lambda bgr, rng, dst: dst.write_bytes(rng.bytes(4096)), "bad"),
        ("random-bytes-png", ".png", lambda bgr, rng, dst: dst.write_bytes(
            b"\x89PNG\r\n\x1a\n" + rng.bytes(4096)), "bad"),
        ("jpeg-magic-then-random", ".jpg", lambda bgr, rng, dst: dst.write_bytes(
            b"\xff\xd8\xff\xe0" + rng.bytes(2048)), "bad"),
        ("zero-bytes", ".jpg", lambda bgr, rng, dst: dst.write_bytes(b""), "bad"),
        ("text-as-jpg", ".jpg", lambda bgr, rng, dst: dst.write_text("not an image\n"), "bad"),
        ("gif-as-jpg", ".jpg", pil("P", ".gif", format="GIF"), "bad"),
        ("1x1", ".png", resized(1, 1), "bad"),
        ("10x10", ".png", resized(10, 10), "bad"),
        ("300x40", ".png", resized(300, 40), "bad"),
        ("png-bomb", ".png", lambda bgr, rng, dst: png_bomb(dst), "bad"),
        ("16bit-rgb-png", ".png", sixteen(False), "ok"),
        ("16bit-grey-png", ".png", sixteen(True), "ok"),
        ("16bit-grey-tif", ".tif", sixteen(True), "ok"),
        ("rgba-png", ".png", pil("RGBA", ".png"), "ok"),
        ("grey-jpg", ".jpg", pil("L", ".jpg", quality=95), "ok"),
        ("palette-png", ".png", pil("P", ".png", convert=lambda im: im.quantize(256)), "ok"),
        ("grey-alpha-png", ".png", pil("LA", ".png"), "ok"),
        ("cmyk-jpg", ".jpg", pil("CMYK", ".jpg", quality=95), "ok"),
        ("jpg-trailing-bytes", ".jpg", lambda bgr, rng, dst: dst.write_bytes(
            encoded(bgr, ".jpg", (cv2.IMWRITE_JPEG_QUALITY, 95)) + rng.bytes(64)), "ok"),
    ]
    return cases


IMAGE_CASES = image_cases()
