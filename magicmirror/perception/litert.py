"""One LiteRT interpreter for a .tflite model given as a path or as bytes, tensors allocated."""

from __future__ import annotations

from pathlib import Path

from ai_edge_litert.interpreter import Interpreter


def load_interpreter(model: str | Path | bytes, num_threads: int = 1) -> Interpreter:
    if isinstance(model, bytes):
        interp = Interpreter(model_content=model, num_threads=num_threads)
    else:
        interp = Interpreter(model_path=str(model), num_threads=num_threads)
    interp.allocate_tensors()
    return interp
