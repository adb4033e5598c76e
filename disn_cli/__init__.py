"""disn: single-image 3D reconstruction with DISN, running ONNX models on the CPU."""

__version__ = "0.8.0.dev0"  # the release history: CHANGELOG.md
