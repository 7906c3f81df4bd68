"""Quality filters: per-clip statistics of retargeted motion, and threshold rules applied separately."""
