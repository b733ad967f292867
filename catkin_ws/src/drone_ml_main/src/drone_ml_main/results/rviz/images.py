"""Checks on a screenshot of mission.rviz: is it a picture at all, do the image panels show a camera image and a
U-Net mask, does the 3D view show the terrain and the Iris (regions: :mod:`.window`)."""
from __future__ import annotations

from pathlib import Path
from typing import Dict, Iterable, Optional, Tuple

from drone_ml_main.results.rviz.window import VIEW_REGION, panel_regions


def image_has_content(path: Path, region: Optional[Tuple[float, float, float, float]] = None,
                      min_std: float = 6.0, min_colours: int = 8) -> bool:
    """True when the PNG (or ``region`` = (x0, y0, x1, y1) as fractions of its width/height) is a real picture:
    readable, not one uniform colour (pixel std >= min_std) and with at least ``min_colours`` distinct colours."""
    import cv2
    import numpy as np

    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None or img.size == 0:
        return False
    if region is not None:
        h, w = img.shape[:2]
        x0, y0, x1, y1 = region
        img = img[int(y0 * h):max(int(y1 * h), int(y0 * h) + 1), int(x0 * w):max(int(x1 * w), int(x0 * w) + 1)]
        if img.size == 0:
            return False
    if float(img.std()) < min_std:
        return False
    packed = img.reshape(-1, 3).astype(np.int32)
    colours = np.unique((packed[:, 0] << 16) | (packed[:, 1] << 8) | packed[:, 2]).size
    return colours >= min_colours


def panel_metrics(path: Path) -> Dict[str, Dict[str, float]]:
    """Per image panel of a mission.rviz screenshot: fractions of its pixels that are saturated colour (sat), cube
    red (red), black (black) and white (white). rviz's "No Image" placeholder is ~90 % white and colourless."""
    import cv2

    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    out: Dict[str, Dict[str, float]] = {}
    if img is None:
        return out
    h, w = img.shape[:2]
    for name, (x0, y0, x1, y1) in panel_regions((w, h)).items():
        r = img[int(y0 * h):int(y1 * h), int(x0 * w):int(x1 * w)]
        if r.size == 0:
            continue
        hsv = cv2.cvtColor(r, cv2.COLOR_BGR2HSV)
        grey = cv2.cvtColor(r, cv2.COLOR_BGR2GRAY)
        hue, sat, val = hsv[..., 0], hsv[..., 1], hsv[..., 2]
        out[name] = {"sat": float((sat > 60).mean()),
                     "red": float((((hue < 8) | (hue > 172)) & (sat > 120) & (val > 60)).mean()),
                     "black": float((grey < 10).mean()), "white": float((grey > 245).mean())}
    return out


def scene_view_metrics(path: Path, window_px: int = 60) -> Dict[str, float]:
    """What the 3D view of a mission.rviz screenshot shows: ``terrain``, the fraction of its pixels in the scene
    markers' terrain and tree colours (saturated yellow to green; rviz's background and grid are grey), and
    ``dark_at_centre``, the number of dark grey pixels (the Iris's body and arms, 0.12-0.27 grey) within
    ``window_px`` of the view's centre. {} for an unreadable file."""
    import cv2
    import numpy as np

    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        return {}
    h, w = img.shape[:2]
    x0, y0, x1, y1 = VIEW_REGION
    view = img[int(y0 * h):int(y1 * h), int(x0 * w):int(x1 * w)]
    hsv = cv2.cvtColor(view, cv2.COLOR_BGR2HSV)
    terrain = (hsv[..., 1] > 50) & (hsv[..., 0] >= 10) & (hsv[..., 0] <= 90)
    cy, cx = view.shape[0] // 2, view.shape[1] // 2
    centre = view[max(cy - window_px, 0):cy + window_px, max(cx - window_px, 0):cx + window_px].astype(np.int16)
    spread = centre.max(axis=2) - centre.min(axis=2)
    dark = (centre.max(axis=2) < 90) & (spread < 14)
    return {"terrain": float(terrain.mean()), "dark_at_centre": float(dark.sum())}


def camera_panels_have_content(path: Path, names: Iterable[str] = ("Frontal camera", "U-Net prediction_img"),
                               need_cubes: bool = True) -> Dict[str, bool]:
    """{display name: the panel shows a real image} for image panels of a mission.rviz screenshot.

    Camera / contour panel: coloured (>= 10 % saturated pixels; the "No Image" placeholder is grey) and, with
    ``need_cubes``, some cube red (>= 0.1 %). U-Net mask panel: a binary mask, mostly black (>= 30 %) with white
    blobs (0.1 % .. 60 % white; the placeholder is ~90 % white); without ``need_cubes`` an all-black mask counts.
    """
    metrics = panel_metrics(path)
    result: Dict[str, bool] = {}
    for name in names:
        m = metrics.get(name)
        if m is None:
            result[name] = False
        elif "prediction" in name:
            result[name] = m["black"] >= 0.3 and m["white"] < 0.6 and (m["white"] >= 0.001 or not need_cubes)
        else:
            result[name] = m["sat"] >= 0.1 and (m["red"] >= 0.001 or not need_cubes)
    return result


def marks_near(path: Path, centre: Tuple[float, float], half_w: int = 15, half_h: int = 15) -> Dict[str, float]:
    """What rviz draws in a box of a screenshot around ``centre`` (x, y pixels; e.g. :func:`.window.view_pixel`
    of a frame): ``axes``, the pixels of TF axes (saturated red, green or blue: the TF display's x, y, z; the
    Iris's front rotors are a paler, greener blue and the terrain yellow to green, at lower saturation), ``dark``,
    the Iris's body, arms and rear rotors (near-black grey, darker than rviz's 48-grey background), ``text``, light
    grey to white (the TF display's frame names, each centred on its frame; the grid is darker), ``text_x0``,
    ``text_x1``, the leftmost and rightmost x of those, and ``mark_x``, ``mark_y``, the mean x, y of the axes and
    dark pixels together (nan without any). {} for an unreadable file."""
    import cv2
    import numpy as np

    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        return {}
    h, w = img.shape[:2]
    cx, cy = int(round(centre[0])), int(round(centre[1]))
    x0, y0 = max(cx - half_w, 0), max(cy - half_h, 0)
    box = img[y0:min(cy + half_h + 1, h), x0:min(cx + half_w + 1, w)]
    nan = float("nan")
    if box.size == 0:
        return {"axes": 0.0, "dark": 0.0, "text": 0.0, "text_x0": nan, "text_x1": nan, "mark_x": nan, "mark_y": nan}
    hsv = cv2.cvtColor(box, cv2.COLOR_BGR2HSV)
    hue, sat, val = hsv[..., 0].astype(np.int16), hsv[..., 1], hsv[..., 2]
    pure = (sat > 200) & (val > 70)
    axes = pure & ((hue <= 6) | (hue >= 174) | ((hue >= 52) & (hue <= 68)) | ((hue >= 114) & (hue <= 126)))
    grey = box.astype(np.int16)
    dark = (grey.max(axis=2) < 40) & (grey.max(axis=2) - grey.min(axis=2) < 10)
    light = (grey.min(axis=2) > 180) & (grey.max(axis=2) - grey.min(axis=2) < 30)
    text_xs = np.nonzero(light)[1]
    mark_ys, mark_xs = np.nonzero(axes | dark)
    return {"axes": float(axes.sum()), "dark": float(dark.sum()), "text": float(light.sum()),
            "text_x0": float(text_xs.min() + x0) if text_xs.size else nan,
            "text_x1": float(text_xs.max() + x0) if text_xs.size else nan,
            "mark_x": float(mark_xs.mean() + x0) if mark_xs.size else nan,
            "mark_y": float(mark_ys.mean() + y0) if mark_ys.size else nan}
