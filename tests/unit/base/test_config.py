from pathlib import Path

import pytest
import yaml

from testpaths import DEFAULT_CONFIG
from cmoffset.config import deep_update, load_config
from cmoffset.errors import ConfigError


def test_shipped_config_is_valid():
    cfg = load_config(DEFAULT_CONFIG)
    assert cfg["satellites"] == ["C"]
    assert cfg["estimate"]["weights_af"] == [0.01, 1.0, 1.0]   # paper eq. 8
    assert cfg["start"] == "2018-05-22"


@pytest.mark.parametrize("override, named", [
    ({"source": "ftp"}, "source"),
    ({"satellites": ["E"]}, "satellites[0]"),
    ({"filters": {"cascade": [{"btype": "highpass", "order": 0, "cutoff_hz": 0.03}]}}, "filters.cascade[0].order"),
    ({"estimate": {"weights_af": [1, 1]}}, "estimate.weights_af"),
    ({"sattelites": ["C"]}, "sattelites"),
    ({"estimate": {"wieghts_af": [1, 1, 1]}}, "wieghts_af"),
    ({"simulation": {"n_events": 26}}, "simulation.n_events"),
    ({"start": "2018-13-01"}, "start"),
    ({"end": "2017-01-01"}, "end"),
])
def test_bad_values_are_named_in_one_line(override, named):
    with pytest.raises(ConfigError) as err:
        load_config(DEFAULT_CONFIG, override)
    msg = str(err.value)
    assert named in msg and "\n" not in msg


def test_deep_update_merges_nested():
    assert deep_update({"a": {"b": 1, "c": 2}}, {"a": {"c": 3}}) == {"a": {"b": 1, "c": 3}}


SECTIONS = {"filters": ("cmoffset.estimator.filters:filter_config", "bridge_max_s"),
            "estimate": ("cmoffset.estimator.prepare:estimate_config", "guard_s"),
            "sca1b": ("cmoffset.attitude.rates:sca_config", "max_lag_s"),
            "mission": ("cmoffset.mission.calibration:mission_config", "trim_sigma_um"),
            "fetch": ("cmoffset.sources.settings:fetch_settings", "backoff_s")}


@pytest.mark.parametrize("section", sorted(SECTIONS))
def test_section_defaults_live_in_the_schema_only(section):
    """The library's defaults are the schema's (one home): every key of the section has a schema
    default, the section function returns exactly those for an empty config, and a value the
    config sets wins over it."""
    import importlib

    from cmoffset.config import SCHEMA_PATH, schema_defaults

    where, key = SECTIONS[section]
    mod, fn = where.split(":")
    section_config = getattr(importlib.import_module(mod), fn)
    props = yaml.safe_load(SCHEMA_PATH.read_text())["properties"][section]["properties"]
    assert set(schema_defaults(section)) == set(props)
    assert section_config({}) == schema_defaults(section)
    assert section_config({section: {key: 33.25}})[key] == 33.25 != schema_defaults(section)[key]
    # the sources hold no second copy of a section's defaults
    src = Path(importlib.import_module(mod).__file__).read_text()
    assert ".setdefault(" not in src.split(f"def {fn}(", 1)[1].split("\ndef ", 1)[0]


def test_a_key_left_out_takes_the_schema_default_in_the_validated_config():
    from cmoffset.config import schema_defaults, validate_config

    cfg = load_config()
    del cfg["estimate"]["guard_s"]
    out = validate_config(cfg)
    assert out["estimate"]["guard_s"] == schema_defaults("estimate")["guard_s"]
    assert out["estimate"]["weights_af"] == load_config()["estimate"]["weights_af"]
