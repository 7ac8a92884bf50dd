"""The model version: part of every run's cache key. Change it only when results change."""
MODEL_VERSION = "1"
