"""Gateware of the trinocular stereo core, and what describes the hardware (config, tables)."""

from .config import StereoConfig

__all__ = ["StereoConfig"]
