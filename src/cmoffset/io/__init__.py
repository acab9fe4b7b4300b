"""Level-1 readers for the GRACE-FO RL04 ASCII products (DESIGN.md section 3), one module per product.

- :mod:`cmoffset.io.header`: what every reader shares (file and archive names, sources, the YAML
  header, windowed reads, parsing, duplicates and gaps, the simulator's header mark);
- :mod:`cmoffset.io.acc1a`: ACC1A, 10 Hz accelerometer data (AF);
- :mod:`cmoffset.io.sca1b`: SCA1B, 1 Hz star-camera quaternions (SRF -> inertial);
- :mod:`cmoffset.io.mag1b`: MAG1B, 1 Hz magnetometer and torquer currents (optional).

The writers (simulated mission, tests) are in :mod:`cmoffset.simulate.level1`.
"""

from .acc1a import ACC1A_DROP_BITS, ACC1A_FIELDS, ACC1A_LEAD, DEFAULT_PROD_FLAG, read_acc1a, read_acc1a_files
from .header import (AXES, END_OF_HEADER, QUAT, SIMULATED_MARK, SIMULATED_TEXT, TORQUERS, archive_relpath,
                     extract_members, marked_simulated, product_filename)
from .mag1b import MAG1B_COLUMNS, read_mag1b, read_mag1b_files
from .sca1b import SCA1B_COLUMNS, read_sca1b, read_sca1b_files, sign_continuous

__all__ = [
    "ACC1A_DROP_BITS", "ACC1A_FIELDS", "ACC1A_LEAD", "AXES", "DEFAULT_PROD_FLAG", "END_OF_HEADER",
    "MAG1B_COLUMNS", "QUAT", "SCA1B_COLUMNS", "SIMULATED_MARK", "SIMULATED_TEXT", "TORQUERS",
    "archive_relpath", "extract_members", "marked_simulated", "product_filename", "read_acc1a",
    "read_acc1a_files", "read_mag1b", "read_mag1b_files", "read_sca1b", "read_sca1b_files",
    "sign_continuous",
]
