import numpy as np

def shooting(G: np.ndarray, grad: np.ndarray, lam: np.ndarray, w: np.ndarray, lo: float, hi: float,
             max_sweeps: int, tol: float) -> int: ...
