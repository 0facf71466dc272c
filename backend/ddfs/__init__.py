"""DDFS Lab: dashboard and REST API for dual-driving feed system test benches."""

__version__ = "0.1.0"
