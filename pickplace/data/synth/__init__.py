"""The built-in synthetic workspace: `python -m pickplace.data.synth`."""

from pickplace.data.synth.generate import SynthConfig, build, write

__all__ = ["SynthConfig", "build", "write"]
