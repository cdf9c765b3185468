"""Built-in backend plugins: PyTorch + torchdiffeq and JAX + diffrax."""
