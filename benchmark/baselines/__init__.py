"""Reference methods scored beside submissions: simple baselines (``simple``) and the paper's SGDiT (``sgdit``)."""
