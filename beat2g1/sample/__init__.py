"""The embedded sample corpus: synthetic takes in BEAT2's exact file formats, for offline runs and tests."""

from beat2g1.sample.corpus import (
    BODY_MODEL_FILE,
    BROKEN_EVERY,
    BROKEN_FILES,
    BROKEN_KINDS,
    FLOOR_OFFSETS,
    LANGUAGE_DIR,
    MOTION_DEFECTS,
    PHYSICAL_DEFECTS,
    SAMPLE_VERSION,
    TRAIT_EXPECTATIONS,
    CorpusSize,
    SampleConfig,
    break_files,
    write_sample_corpus,
)

__all__ = ["BODY_MODEL_FILE", "BROKEN_EVERY", "BROKEN_FILES", "BROKEN_KINDS", "FLOOR_OFFSETS", "LANGUAGE_DIR",
           "MOTION_DEFECTS", "PHYSICAL_DEFECTS", "SAMPLE_VERSION", "TRAIT_EXPECTATIONS", "CorpusSize", "SampleConfig",
           "break_files", "write_sample_corpus"]
