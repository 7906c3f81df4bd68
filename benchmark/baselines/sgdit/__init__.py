"""SGDiT, the paper's speech-grounded diffusion transformer, as the benchmark's reference baseline.

Modules (one concept each): :mod:`.config` (model and training configuration, presets), :mod:`.attention`
(the global-local transcript cross-attention, eqs. (4)-(6)), :mod:`.model` (the SGDiT velocity network),
:mod:`.flow` (rectified-flow loss and Euler sampler), :mod:`.data` (cropping and batching), :mod:`.checkpoint`
(safetensors checkpoints), :mod:`.train`, :mod:`.predict` and :mod:`.cli`.  Conditioning (audio and text
encoders, feature cache) lives in :mod:`.conditioning` and its friends.

Heavy imports stay in the submodules: ``import benchmark.baselines.sgdit`` does not import torch.
"""
