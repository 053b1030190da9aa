"""The deployed path: an export folder run with onnxruntime, numpy and OpenCV only (no torch)."""
