"""Target segmentation U-Net (thesis 3.1): model, frame preprocessing, inference, checkpoints and metrics.

The network takes a frontal camera frame (168 rows x 112 columns, BGR as the camera publishes it, normalised by
255) and returns, for every pixel, the probability that it belongs to a target. The thesis mask is that
probability times 255 as a grey-scale uint8 image; a pixel is a target pixel when its mask value is >= 200.

Shapes follow PyTorch: images are N x C x H x W tensors, frames and masks are H x W (x 3) numpy arrays.
"""
from __future__ import annotations

import io
import json
import os
import pickle
import warnings
from pathlib import Path
from typing import Any, Dict, List, NamedTuple, Optional, Tuple, Union

import cv2
import numpy as np
import torch
from torch import nn

from drone_ml_main.atomic_io import atomic_write_bytes
from drone_ml_main.params import PACKAGE_DIR
from drone_ml_main.segmentation.runtimes import DEFAULT_RUNTIME, OnnxUNet, check_runtime


PathLike = Union[str, os.PathLike]

#: Frame size the thesis network was designed for (thesis 3.1.2): rows, columns.
INPUT_HEIGHT: int = 168
INPUT_WIDTH: int = 112
#: Mask value (0..255) from which a pixel counts as target (thesis 3.1.1).
TARGET_THRESHOLD: int = 200
#: Number of 2 x 2 max-poolings; H and W must be multiples of 2 ** DEPTH (168 x 112 -> 21 x 14).
DEPTH: int = 3

MODEL_DIR: Path = PACKAGE_DIR / "segmentation_model" / "model"
DEFAULT_MODEL_PATH: Path = MODEL_DIR / "unet_weights.pt"


class ShippedUNet(NamedTuple):
    """A U-Net that ships with the package: its weights file, its width and the torch threads it was trained on
    (training is reproducible for the same thread count; ``make train-segmentation UNET=name``)."""

    path: Path
    base_channels: int
    train_threads: int


#: The shipped U-Nets by the names ``~model`` and the launch files' ``unet`` argument take (docs/evaluation.md,
#: "Segmentation"): ``small``, base 4 channels (at most 32 feature maps), is the default; ``thesis64``, base 8 (at most
#: 64, the thesis's network, 3.1.2), is trained on the same data set the same way.
SHIPPED_MODELS: Dict[str, ShippedUNet] = {"small": ShippedUNet(DEFAULT_MODEL_PATH, 4, 1),
                                          "thesis64": ShippedUNet(MODEL_DIR / "unet64_weights.pt", 8, 2)}
DEFAULT_MODEL_NAME: str = "small"
TRAIN_COMMAND: str = "make train-segmentation"
_CHECKPOINT_FORMAT: str = "drone_ml_main.unet/1"
# What torch.load raises for a file that is not a whole checkpoint: a truncated zip (OSError EINVAL, RuntimeError
# from the zip reader), an empty file (EOFError), stray bytes (UnpicklingError, KeyError, ValueError).
_UNREADABLE = (OSError, RuntimeError, EOFError, pickle.UnpicklingError, KeyError, ValueError, IndexError)


class CheckpointError(ValueError):
    """A U-Net weights file that cannot be used; the message names the file and what is wrong with it."""


class _DoubleConv(nn.Sequential):
    """Two 3 x 3 same-padding convolutions, each followed by a ReLU (one U-Net stage)."""

    def __init__(self, in_channels: int, out_channels: int) -> None:
        super().__init__(
            nn.Conv2d(in_channels, out_channels, kernel_size=3, padding=1),
            nn.ReLU(inplace=True),
            nn.Conv2d(out_channels, out_channels, kernel_size=3, padding=1),
            nn.ReLU(inplace=True),
        )


class UNet(nn.Module):
    """The thesis's reduced U-Net (figure 3.1).

    Contracting path: three stages of two 3 x 3 convolutions + ReLU, each followed by a 2 x 2 max-pooling
    (168 x 112 -> 84 x 56 -> 42 x 28 -> 21 x 14). Bottleneck: two convolutions at 21 x 14 with
    ``8 * base_channels`` feature maps (64 by default, the thesis maximum). Expanding path: three 2 x 2 stride-2
    transposed convolutions, each concatenated with the encoder features of the same size (skip connection) and
    followed by two convolutions. A 1 x 1 convolution and a sigmoid give the per-pixel target probability.

    :param base_channels: feature maps of the first stage; the stages have 1, 2, 4 and 8 times as many
        (default 8 -> 8, 16, 32, 64; about 121k parameters).
    :param in_channels: input channels (default 3, BGR).

    Input: N x in_channels x H x W float tensor in [0, 1], H and W multiples of 8 (thesis: 168 x 112).
    Output: N x 1 x H x W probabilities in [0, 1].
    The bottleneck stage is the ``bottleneck`` attribute (its output is N x 8*base_channels x H/8 x W/8).
    """

    def __init__(self, base_channels: int = 8, in_channels: int = 3) -> None:
        super().__init__()
        if base_channels < 1 or in_channels < 1:
            raise ValueError(f"base_channels and in_channels must be >= 1, got {base_channels}, {in_channels}")
        self.base_channels = int(base_channels)
        self.in_channels = int(in_channels)
        widths = [self.base_channels * 2 ** i for i in range(DEPTH + 1)]
        self.encoders = nn.ModuleList(
            _DoubleConv(c_in, c_out) for c_in, c_out in zip([self.in_channels] + widths[:DEPTH - 1], widths[:DEPTH]))
        self.pool = nn.MaxPool2d(kernel_size=2, stride=2)
        self.bottleneck = _DoubleConv(widths[DEPTH - 1], widths[DEPTH])
        self.upsamplers = nn.ModuleList(
            nn.ConvTranspose2d(widths[i + 1], widths[i], kernel_size=2, stride=2) for i in reversed(range(DEPTH)))
        # After concatenation a decoder stage sees the up-sampled maps plus the same number of skip maps.
        self.decoders = nn.ModuleList(_DoubleConv(2 * widths[i], widths[i]) for i in reversed(range(DEPTH)))
        self.head = nn.Conv2d(widths[0], 1, kernel_size=1)
        self._init_weights()

    def _init_weights(self) -> None:
        # He initialisation keeps the activation scale through the ReLU stack (PyTorch's default init shrinks it,
        # which made the first epochs on the thesis-sized data set markedly slower); the sigmoid head gets Glorot.
        for module in self.modules():
            if isinstance(module, (nn.Conv2d, nn.ConvTranspose2d)):
                if module is self.head:
                    nn.init.xavier_uniform_(module.weight)
                else:
                    nn.init.kaiming_normal_(module.weight, nonlinearity="relu")
                nn.init.zeros_(module.bias)

    @property
    def max_channels(self) -> int:
        """Largest number of feature maps of any layer (the bottleneck's)."""
        return self.base_channels * 2 ** DEPTH

    def check_input(self, x: torch.Tensor) -> None:
        """ValueError naming the shape unless ``x`` is N x in_channels x H x W with H, W multiples of 8."""
        if x.ndim != 4 or x.shape[1] != self.in_channels:
            raise ValueError(f"expected an N x {self.in_channels} x H x W tensor, got {tuple(x.shape)}")
        factor = 2 ** DEPTH
        if x.shape[2] % factor or x.shape[3] % factor:
            raise ValueError(f"H and W must be multiples of {factor} (thesis frames: {INPUT_HEIGHT} x "
                             f"{INPUT_WIDTH}), got {x.shape[2]} x {x.shape[3]}")

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Per-pixel target probabilities, N x 1 x H x W, for an N x C x H x W input in [0, 1]."""
        self.check_input(x)
        skips: List[torch.Tensor] = []
        for encoder in self.encoders:
            x = encoder(x)
            skips.append(x)
            x = self.pool(x)
        x = self.bottleneck(x)
        for upsample, decoder, skip in zip(self.upsamplers, self.decoders, reversed(skips)):
            x = decoder(torch.cat([upsample(x), skip], dim=1))
        return torch.sigmoid(self.head(x))


def count_parameters(model: nn.Module) -> int:
    """Number of trainable parameters."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)


def preprocess(bgr: np.ndarray) -> torch.Tensor:
    """An H x W x 3 uint8 BGR frame as the 1 x 3 x H x W float32 network input in [0, 1] (divided by 255).

    The channel order is kept: the network is trained on BGR, as the camera publishes it (thesis 3.2.2).
    Raises ValueError for anything but an H x W x 3 uint8 array.
    """
    if not isinstance(bgr, np.ndarray):
        raise ValueError(f"expected an H x W x 3 uint8 numpy array, got {type(bgr).__name__}")
    if bgr.dtype != np.uint8:
        raise ValueError(f"expected a uint8 BGR frame (0..255), got dtype {bgr.dtype}")
    if bgr.ndim != 3 or bgr.shape[2] != 3 or bgr.shape[0] == 0 or bgr.shape[1] == 0:
        raise ValueError(f"expected an H x W x 3 BGR frame, got shape {bgr.shape}")
    chw = np.ascontiguousarray(bgr.transpose(2, 0, 1))
    return torch.from_numpy(chw).unsqueeze(0).float().div_(255.0)


def probability_to_mask(probability: np.ndarray) -> np.ndarray:
    """Probabilities in [0, 1] as the thesis's uint8 grey-scale mask: probability * 255, truncated."""
    return (np.clip(probability, 0.0, 1.0) * 255.0).astype(np.uint8)


def predict_mask(model: Union[nn.Module, OnnxUNet], bgr: np.ndarray) -> np.ndarray:
    """The thesis mask of one frame: H x W uint8, the target probability of each pixel times 255.

    :param model: a UNet (put it in eval mode, as load_model does), or one prepared by :func:`load_inference_model`
        for either runtime.
    :param bgr: H x W x 3 uint8 BGR frame, H and W multiples of 8 (thesis: 168 x 112).
    """
    x = preprocess(bgr)
    if isinstance(model, OnnxUNet):  # the onnxruntime runtime (segmentation.runtimes)
        return probability_to_mask(model.probability(x))
    device = next(model.parameters()).device
    with torch.inference_mode():
        probability = model(x.to(device))[0, 0].cpu().numpy()
    return probability_to_mask(probability)


def binary_mask(mask: np.ndarray, threshold: int = TARGET_THRESHOLD) -> np.ndarray:
    """Target pixels of a uint8 thesis mask: a bool H x W array, True where ``mask >= threshold`` (default 200)."""
    return np.asarray(mask) >= threshold


def save_checkpoint(model: UNet, path: PathLike, meta: Optional[Dict[str, Any]] = None) -> Path:
    """Write the weights, the constructor arguments and ``meta`` to ``path`` atomically; returns the path.

    The file is written next to the target and moved over it with os.replace, so a reader never sees a half
    written checkpoint. ``meta`` must be JSON-like (dict / list / str / int / float / bool / None), which is what
    torch.load(weights_only=True) can read back; it is stored as its JSON round trip (tuples become lists).
    """
    try:
        # The JSON round trip also turns str subclasses (torch.__version__) and tuples into plain types.
        meta = json.loads(json.dumps({} if meta is None else dict(meta), allow_nan=True))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"checkpoint meta must be JSON-like (str, numbers, bools, None, lists, dicts): {exc}") from exc
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "format": _CHECKPOINT_FORMAT,
        "config": {"base_channels": model.base_channels, "in_channels": model.in_channels},
        "state_dict": {k: v.detach().cpu() for k, v in model.state_dict().items()},
        "meta": meta,
    }
    buffer = io.BytesIO()
    torch.save(payload, buffer)
    atomic_write_bytes(target, buffer.getvalue())
    return target


def checkpoint_path(name_or_path: Optional[PathLike] = None) -> Path:
    """The checkpoint file of a shipped model's name (:data:`SHIPPED_MODELS`), else ``name_or_path`` as a file path;
    None or '' give the default, ``small``. A name wins over a file of that name in the current folder."""
    if name_or_path is None or str(name_or_path) == "":
        return SHIPPED_MODELS[DEFAULT_MODEL_NAME].path
    shipped = SHIPPED_MODELS.get(str(name_or_path))
    return shipped.path if shipped is not None else Path(name_or_path)


def checkpoint_name(name_or_path: Optional[PathLike] = None) -> str:
    """The shipped model's name that ``name_or_path`` designates, or the path as given for any other file."""
    target = checkpoint_path(name_or_path).resolve()
    names = [name for name, shipped in SHIPPED_MODELS.items() if shipped.path.resolve() == target]
    return names[0] if names else str(name_or_path)


def load_checkpoint(path: Optional[PathLike] = None) -> Tuple[UNet, Dict[str, Any]]:
    """The UNet (eval mode, CPU) and the meta dict stored by save_checkpoint.

    :param path: checkpoint file or the name of a shipped one (:func:`checkpoint_path`; default: ``small``,
        segmentation_model/model/unet_weights.pt of this package).
    Raises FileNotFoundError, naming the training command, when the file is missing, and CheckpointError (a
    ValueError) naming the file when it cannot be read (a folder, no permission), is truncated, corrupt, not a
    checkpoint of this package, or its weights do not fit the network or are not finite.
    """
    target = checkpoint_path(path)
    _check_readable(target)
    payload = _read_payload(target)
    try:
        model = UNet(**payload["config"])
        model.load_state_dict(payload["state_dict"])
        meta = dict(payload.get("meta", {}))
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:
        raise CheckpointError(f"{target}: damaged U-Net checkpoint ({_first_line(exc)}); {_remedy(target)}") from None
    if not all(torch.isfinite(t).all() for t in model.state_dict().values() if t.is_floating_point()):
        raise CheckpointError(f"{target}: the U-Net weights hold NaN or infinite values (a diverged training run "
                              f"or a damaged file); {_remedy(target)}")
    model.eval()
    return model, meta


def train_command(target: Path) -> str:
    """The make command that trains the checkpoint at ``target`` (a shipped one's, with its UNET= name)."""
    name = checkpoint_name(target)
    return TRAIN_COMMAND if name in (DEFAULT_MODEL_NAME, str(target)) else f"{TRAIN_COMMAND} UNET={name}"


def _remedy(target: Path) -> str:
    return f"restore the shipped file from git or retrain with `{train_command(target)}`"


def _check_readable(target: Path) -> None:
    """FileNotFoundError (naming the training command) or CheckpointError when ``target`` cannot be opened, so a
    folder or a file without read permission is named as such, not reported as corrupt (nor as a traceback)."""
    try:
        with open(target, "rb") as f:
            f.read(1)
    except (FileNotFoundError, NotADirectoryError):
        if not target.suffix and str(target) == target.name:  # a bare word: a mistyped shipped name
            raise FileNotFoundError(f"no U-Net weights at {target}: no such shipped U-Net (shipped: "
                                    f"{', '.join(SHIPPED_MODELS)}) and no such file") from None
        name = checkpoint_name(target)
        train = f"`{train_command(target)}`" if name in SHIPPED_MODELS else \
            f"segmentation_model/model/train_model.py --out {target}, as `{TRAIN_COMMAND}` does for the shipped one"
        raise FileNotFoundError(f"no U-Net weights at {target}: train the segmentation model first ({train})") from None
    except IsADirectoryError:
        raise CheckpointError(f"{target} is a folder, not a U-Net weights file") from None
    except OSError as exc:
        raise CheckpointError(f"{target}: cannot read the U-Net weights file ({exc.strerror or exc})") from None


def _first_line(exc: BaseException, limit: int = 160) -> str:
    """'Type: the gist of the message', cut to ``limit`` characters: torch's messages run to paragraphs of
    advice that does not apply here (the weights_only note of an UnpicklingError, miniz's bug-report hint)."""
    if isinstance(exc, pickle.UnpicklingError):
        return "UnpicklingError: no torch checkpoint data"
    lines = [line.strip() for line in str(exc).strip().splitlines() if line.strip()]
    if not lines:
        return type(exc).__name__
    gist = lines[0].split(". ")[0]
    if gist.endswith(":") and len(lines) > 1:  # "Error(s) in loading state_dict for UNet:" + the first error
        gist = f"{gist} {lines[1]}"
    text = f"{type(exc).__name__}: {gist}"
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _read_payload(target: Path) -> Dict[str, Any]:
    """The dict save_checkpoint wrote to ``target``; CheckpointError naming the file when it is anything else."""
    try:
        payload = torch.load(target, map_location="cpu", weights_only=True)
    except _UNREADABLE as exc:
        raise CheckpointError(f"{target}: corrupt or truncated U-Net weights file, torch cannot read it "
                              f"({_first_line(exc)}); {_remedy(target)}") from None
    if not isinstance(payload, dict) or payload.get("format") != _CHECKPOINT_FORMAT:
        raise CheckpointError(f"{target} is not a drone_ml_main U-Net checkpoint (written by save_checkpoint)")
    return payload


def load_model(path: Optional[PathLike] = None) -> UNet:
    """The trained UNet in eval mode on CPU (default path: segmentation_model/model/unet_weights.pt).

    Raises as load_checkpoint: FileNotFoundError for a missing file, CheckpointError for an unusable one.
    """
    return load_checkpoint(path)[0]


# --- metrics (pure numpy; arrays are read as booleans, non-zero = target) ---------------------------------------

def _pair(pred: np.ndarray, true: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    p, t = np.asarray(pred).astype(bool), np.asarray(true).astype(bool)
    if p.shape != t.shape:
        raise ValueError(f"prediction and ground truth shapes differ: {p.shape} vs {t.shape}")
    return p, t


def iou(pred_bool: np.ndarray, true_bool: np.ndarray) -> float:
    """Intersection over union of the target pixels, |P & T| / |P | T|; 1.0 when both are empty."""
    p, t = _pair(pred_bool, true_bool)
    union = np.count_nonzero(p | t)
    return 1.0 if union == 0 else np.count_nonzero(p & t) / union


def dice(pred_bool: np.ndarray, true_bool: np.ndarray) -> float:
    """Dice coefficient (F1 of the target pixels), 2 |P & T| / (|P| + |T|); 1.0 when both are empty."""
    p, t = _pair(pred_bool, true_bool)
    total = np.count_nonzero(p) + np.count_nonzero(t)
    return 1.0 if total == 0 else 2.0 * np.count_nonzero(p & t) / total


def pixel_accuracy(pred_bool: np.ndarray, true_bool: np.ndarray) -> float:
    """Fraction of pixels whose label (target / not target) is right (thesis 3.2.4 accuracy)."""
    p, t = _pair(pred_bool, true_bool)
    if p.size == 0:
        raise ValueError("pixel accuracy of an empty mask")
    return np.count_nonzero(p == t) / p.size


def count_found_objects(pred_bool: np.ndarray, true_mask: np.ndarray, min_pixels: int = 20) -> Tuple[int, int]:
    """(found, total) target objects; see object_recall for the definition."""
    p, t = _pair(pred_bool, true_mask)
    if p.ndim != 2:
        raise ValueError(f"object counting needs H x W masks, got shape {p.shape}")
    n_labels, labels, stats, centroids = cv2.connectedComponentsWithStats(t.astype(np.uint8), connectivity=8)
    contours, _ = cv2.findContours(p.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    # Filling the external contours makes a region's holes part of it, as a contour-based detector sees it.
    filled = np.zeros(p.shape, dtype=np.uint8)
    if contours:
        cv2.drawContours(filled, contours, -1, color=1, thickness=cv2.FILLED)
    filled_bool = filled.astype(bool)
    found = total = 0
    for label in range(1, n_labels):  # label 0 is the background
        if stats[label, cv2.CC_STAT_AREA] < min_pixels:
            continue
        total += 1
        cx, cy = centroids[label]
        row = min(max(int(round(cy)), 0), p.shape[0] - 1)
        col = min(max(int(round(cx)), 0), p.shape[1] - 1)
        if filled_bool[row, col] or np.any(filled_bool[labels == label]):
            found += 1
    return found, total


def object_recall(pred_bool: np.ndarray, true_mask: np.ndarray, min_pixels: int = 20) -> float:
    """Fraction of the true target objects that the prediction finds.

    True objects are the 8-connected components of ``true_mask`` with at least ``min_pixels`` pixels (smaller
    ones are annotation specks and are not counted). Predicted regions are the external contours of
    ``pred_bool`` (cv2.findContours, RETR_EXTERNAL), filled, so holes belong to the region. A true object is
    found when a predicted region shares at least one pixel with it or contains its centroid (rounded to the
    nearest pixel). One predicted region may find several objects (thesis figure 3.7a: superimposed targets).

    :param pred_bool: H x W predicted target pixels (e.g. binary_mask(predict_mask(...))).
    :param true_mask: H x W ground truth, non-zero = target.
    :param min_pixels: smallest true component that counts as an object (default 20 pixels).
    :return: found / total, or NaN when the ground truth has no object (sum count_found_objects over frames
        for a data-set figure).
    """
    found, total = count_found_objects(pred_bool, true_mask, min_pixels)
    return float("nan") if total == 0 else found / total


class InferenceUNet(nn.Module):
    """A trained UNet as the live node runs it: eval mode, channels-last weights, and the network traced and frozen
    by TorchScript for each input size it meets (once, on the first frame of that size).

    The frozen graph runs the very same convolutions without Python between the layers: bit for bit the
    probabilities of the channels-last UNet (test_seg_node.py), about a fifth less time per thesis frame on one CPU
    thread (`make eval-segmentation`). Input checks are the UNet's, on every call; inputs are float32 CPU tensors
    (:func:`preprocess`). ``unet`` is the wrapped network: its parameters are this module's, and the frozen graphs
    hold copies of them as constants, so load weights before the first call (or make a new InferenceUNet).
    """

    def __init__(self, unet: UNet) -> None:
        super().__init__()
        self.unet = unet.eval().to(memory_format=torch.channels_last)
        self._graphs: Dict[Tuple[int, ...], torch.jit.ScriptModule] = {}

    @property
    def base_channels(self) -> int:
        """The wrapped UNet's base_channels."""
        return self.unet.base_channels

    @property
    def in_channels(self) -> int:
        """The wrapped UNet's in_channels."""
        return self.unet.in_channels

    @property
    def max_channels(self) -> int:
        """The wrapped UNet's max_channels."""
        return self.unet.max_channels

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """As UNet.forward; the first input of a shape traces and freezes the graph for it."""
        self.unet.check_input(x)
        key = tuple(x.shape)
        graph = self._graphs.get(key)
        if graph is None:
            with torch.no_grad(), warnings.catch_warnings():
                # the shape checks inside UNet.forward become constants of the trace; check_input above runs
                # them on every call instead
                warnings.simplefilter("ignore", torch.jit.TracerWarning)
                # torch (pinned, setup.sh) marks TorchScript deprecated for torch.compile, which would need a C++
                # toolchain on every machine and generates other kernels (not the same probabilities)
                warnings.simplefilter("ignore", DeprecationWarning)
                graph = torch.jit.freeze(torch.jit.trace(self.unet, torch.zeros(key)))
            self._graphs[key] = graph
        return graph(x)


def prepare_for_inference(model: UNet) -> InferenceUNet:
    """``model`` for CPU inference (:class:`InferenceUNet`: eval mode, channels-last, frozen graphs)."""
    return InferenceUNet(model)


def load_inference_model(path: Optional[PathLike] = None, runtime: str = DEFAULT_RUNTIME
                         ) -> Tuple[Union[InferenceUNet, OnnxUNet], Dict[str, object]]:
    """load_checkpoint(path) prepared for CPU inference on ``runtime`` (segmentation.runtimes.RUNTIMES: torch, the
    reference, or onnxruntime), and the checkpoint meta.

    :raises UnetRuntimeError: an unknown runtime, or onnxruntime not installed.
    """
    check_runtime(runtime)
    model, meta = load_checkpoint(path)
    if runtime == "onnxruntime":
        return OnnxUNet(model), meta
    return prepare_for_inference(model), meta
