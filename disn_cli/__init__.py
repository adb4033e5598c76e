"""disn: single-image 3D reconstruction with DISN, running ONNX models on the CPU."""

__version__ = "0.1.0"
