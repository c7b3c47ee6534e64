"""torchrl-ndi: Neural Density Imitation (Kim et al., NeurIPS 2021) as TorchRL components."""
__version__ = "0.1.0"
