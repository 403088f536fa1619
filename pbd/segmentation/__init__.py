"""Segmentation of a demo log into primitives.

EM/GMM on the CFI (Matsuo 2009) with sticky-HMM decoding and automatic K, Faria's Bayesian
tactile classifier, metrics against ground truth.
"""

from pbd.segmentation.api import METHODS, MODEL_SCHEMAS, load_model, segment
from pbd.segmentation.describe import describe
from pbd.segmentation.em import EM_SCHEMA, EMSegmenter, log_features
from pbd.segmentation.metrics import (
    boundary_f1,
    edit_score,
    evaluate_labels,
    evaluate_segmentation,
    hungarian_mapping,
    matched_accuracy,
)
from pbd.segmentation.tactile import TACTILE_SCHEMA, TactilePrimitiveClassifier

__all__ = [
    "EM_SCHEMA",
    "METHODS",
    "MODEL_SCHEMAS",
    "TACTILE_SCHEMA",
    "EMSegmenter",
    "TactilePrimitiveClassifier",
    "boundary_f1",
    "describe",
    "edit_score",
    "evaluate_labels",
    "evaluate_segmentation",
    "hungarian_mapping",
    "load_model",
    "log_features",
    "matched_accuracy",
    "segment",
]
