"""Build the plant FMU from the Modelica sources in ``fmus/`` with packages from PyPI alone.

The pipeline is: parse and flatten with pymoca (:mod:`.flatten`), solve the flat equations into an explicit
ODE with CasADi (:mod:`.explicit`), generate C for the right-hand side and the outputs, add an FMI 2.0
Co-Simulation layer (``fmi2_cosim.c``), compile with gcc, pack and stamp (:mod:`.build`).
"""

from .build import BuildError, build_fmu, check_fmu, default_fmu_path, default_source_dir, source_hash

__all__ = ["BuildError", "build_fmu", "check_fmu", "default_fmu_path", "default_source_dir", "source_hash"]
