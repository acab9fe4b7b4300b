"""Level-1 readers for the GRACE-FO RL04 ASCII products (docs/formats.md), one module per product.

- :mod:`cmoffset.io.header`: what every reader shares (file and archive names, sources, the YAML
  header and the product it names: every reader refuses another product before it parses a
  column, windowed reads, parsing, duplicates and gaps, the simulator's header mark);
- :mod:`cmoffset.io.acc1a`: ACC1A, 10 Hz accelerometer data (AF), receiver time, GPS with CLK1B;
- :mod:`cmoffset.io.clk1b`: CLK1B, the receiver clock offset, and receiver -> GPS time;
- :mod:`cmoffset.io.tim1b`: TIM1B, OBC -> receiver time mapping;
- :mod:`cmoffset.io.sca1b`: SCA1B, 1 Hz star-camera quaternions (SRF -> inertial);
- :mod:`cmoffset.io.mag1b`: MAG1B, 2 Hz magnetometer and torquer currents (optional);
- :mod:`cmoffset.io.thr1b`: THR1B, thruster activations (optional).

The writers (simulated mission, tests) are in :mod:`cmoffset.simulate.level1`.
"""

from cmoffset.io.acc1a import (
    ACC1A_DROP_BITS,
    ACC1A_FIELDS,
    ACC1A_HEADER_VARIABLES,
    ACC1A_LEAD,
    ACC1A_LRM_BIT,
    DEFAULT_PROD_FLAG,
    prod_flag_fields,
    read_acc1a,
    read_acc1a_files,
)
from cmoffset.io.clk1b import (
    CLK1B_COLUMNS,
    ClockCoverageError,
    gps_to_receiver,
    read_clk1b,
    read_clk1b_files,
    receiver_to_gps,
)
from cmoffset.io.header import (
    AXES,
    END_OF_HEADER,
    QUAT,
    SIMULATED_MARK,
    SIMULATED_TEXT,
    TORQUERS,
    TITLE_INSTRUMENTS,
    archive_relpath,
    check_product,
    extract_members,
    filename_product,
    header_product,
    marked_simulated,
    product_filename,
    read_level1_table,
)
from cmoffset.io.mag1b import MAG1B_COLUMNS, read_mag1b, read_mag1b_files
from cmoffset.io.sca1b import SCA1B_COLUMNS, read_sca1b, read_sca1b_files, sign_continuous
from cmoffset.io.thr1b import THRUSTERS, read_thr1b, read_thr1b_files, thruster_activations
from cmoffset.io.tim1b import TIM1B_COLUMNS, read_tim1b, read_tim1b_files

__all__ = [
    "ACC1A_DROP_BITS", "ACC1A_FIELDS", "ACC1A_HEADER_VARIABLES", "ACC1A_LEAD", "ACC1A_LRM_BIT", "AXES",
    "CLK1B_COLUMNS", "ClockCoverageError", "DEFAULT_PROD_FLAG", "END_OF_HEADER",
    "MAG1B_COLUMNS", "QUAT", "SCA1B_COLUMNS", "SIMULATED_MARK", "SIMULATED_TEXT", "THRUSTERS",
    "TIM1B_COLUMNS", "TITLE_INSTRUMENTS", "TORQUERS",
    "archive_relpath", "check_product", "extract_members", "filename_product", "header_product", "gps_to_receiver", "marked_simulated", "prod_flag_fields",
    "product_filename", "read_acc1a", "read_acc1a_files", "read_clk1b", "read_clk1b_files",
    "read_level1_table", "read_mag1b", "read_mag1b_files", "read_sca1b", "read_sca1b_files",
    "read_thr1b", "read_thr1b_files", "read_tim1b", "read_tim1b_files", "receiver_to_gps",
    "sign_continuous", "thruster_activations",
]
