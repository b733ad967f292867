"""Where the segmentation U-Net runs (thesis 3.2): torch (the reference) or ONNX Runtime, both FP32 on one thread.

``torch`` is :class:`~drone_ml_main.segmentation.unet.InferenceUNet` (channels-last weights, a frozen TorchScript
graph). ``onnxruntime`` is the same trained network exported to ONNX in memory when it is loaded
(``torch.onnx.export``, its TorchScript exporter) and run by ONNX Runtime's CPU provider with one intra-op and one
inter-op thread, sequential execution and FP32 throughout (this CPU has bf16 kernels; nothing here asks for them).
Its probabilities differ from torch's by at most a few 1e-6, which can move a pixel of the uint8 mask (probability
times 255, truncated) by one level; the target pixels (mask >= 200) agree frame for frame on the evaluation frames
(``test_seg_runtimes.py``, ``agri-uav seg eval --runtime onnxruntime`` prints the agreement and both ms/frame).
"""
from __future__ import annotations

import io
import warnings
from typing import TYPE_CHECKING, Any, Dict, Tuple

import numpy as np

if TYPE_CHECKING:  # torch only where a network runs: the names below are read by tools that load none
    import torch

RUNTIMES: Tuple[str, ...] = ("torch", "onnxruntime")
DEFAULT_RUNTIME: str = "torch"  # load_inference_model's: the reference, with the training and evaluation tools
# the control node's in a mission (mission.launch unet_runtime, agri-uav mission --unet-runtime): ONNX Runtime runs
# the shipped small U-Net 1.43x faster here (5.07 -> 3.55 ms a frame, `agri-uav seg eval --runtimes`), with the same
# target pixels, and the golden missions fly with it to the last digit
MISSION_RUNTIME: str = "onnxruntime"
ONNX_OPSET: int = 17  # an opset every ONNX Runtime 1.x since 1.12 runs with the CPU provider's own kernels


class UnetRuntimeError(ValueError):
    """A runtime that is unknown or cannot be loaded here; the message names the remedy."""


class OnnxUNet:
    """A trained U-Net run by ONNX Runtime on one thread, FP32, for one input size (traced on first use of a size,
    as :class:`~drone_ml_main.segmentation.unet.InferenceUNet` freezes one graph per size).

    :param unet: the trained network (eval mode is set here); its weights are copied into each exported graph.
    """

    def __init__(self, unet: "torch.nn.Module") -> None:
        try:
            import onnxruntime
        except ImportError as exc:
            raise UnetRuntimeError(f"unet runtime 'onnxruntime': {exc} (make setup installs it, requirements.txt)") \
                from exc
        self._ort = onnxruntime
        self.unet = unet.eval()
        self._sessions: Dict[Tuple[int, ...], Any] = {}

    @property
    def base_channels(self) -> int:
        """The wrapped UNet's base_channels."""
        return self.unet.base_channels

    def _session(self, shape: Tuple[int, ...]) -> Any:
        session = self._sessions.get(shape)
        if session is None:
            import torch

            graph = io.BytesIO()
            with torch.no_grad(), warnings.catch_warnings():
                warnings.simplefilter("ignore")  # the tracer's warnings on the shape checks, as InferenceUNet's
                torch.onnx.export(self.unet, torch.zeros(shape), graph, dynamo=False, input_names=["bgr"],
                                  output_names=["probability"], opset_version=ONNX_OPSET)
            options = self._ort.SessionOptions()
            options.intra_op_num_threads = 1  # one thread, as the torch path (the node's ~threads: 1)
            options.inter_op_num_threads = 1
            options.execution_mode = self._ort.ExecutionMode.ORT_SEQUENTIAL
            session = self._ort.InferenceSession(graph.getvalue(), options, providers=["CPUExecutionProvider"])
            self._sessions[shape] = session
        return session

    def probability(self, x: "torch.Tensor") -> np.ndarray:
        """The H x W target probability of a 1 x 3 x H x W float32 input in [0, 1] (unet.preprocess)."""
        self.unet.check_input(x)
        array = x.numpy()
        return self._session(tuple(array.shape)).run(None, {"bgr": array})[0][0, 0]


def check_runtime(name: str) -> str:
    """``name`` if it is one of :data:`RUNTIMES`; ValueError naming them otherwise."""
    if name not in RUNTIMES:
        raise UnetRuntimeError(f"unknown unet runtime {name!r} (use one of: {', '.join(RUNTIMES)})")
    return name
