"""One source of truth per flight-software parameter: the dataclass defaults of flight_sw.params equal the
shipped fsw.toml."""
from flight_sw.params import FswParams, fsw_path
from gnc.config import defaults_disagreeing, read_toml


def test_fsw_defaults_are_the_shipped_file():
    assert defaults_disagreeing(FswParams, read_toml(fsw_path())["fsw"]) == []
