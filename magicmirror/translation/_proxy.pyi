import numpy as np

def up_sample(index: np.ndarray, weight: np.ndarray, values: np.ndarray, scale: float,
              base: np.ndarray) -> np.ndarray: ...
