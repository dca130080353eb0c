"""tea_cosim: co-simulation study of ProMP plucking motions for a tea-harvesting robot.

The data flow is one-way: demonstrations -> primitives -> motion -> co-simulation -> outcome -> study.
"""

__version__ = "0.1.0"
__all__ = ["__version__"]
