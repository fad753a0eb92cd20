"""System.replace's 1-based ``stages[N]`` paths: the same System, or the same refusal, as the change written
in the file itself (the preset's TOML edited as a dict, not through ``replace``)."""

import tomllib

import pytest
import tomli_w

from bladerub import load_system
from bladerub.errors import ConfigError
from bladerub.store import presets


def _edited_file(tmp_path, name, edit):
    data = tomllib.loads(presets.read_text(name)[0])
    edit(data)
    path = tmp_path / f"{name}-edited.toml"
    path.write_text(tomli_w.dumps(data))
    return path


def _set_stage2_blade(key, value):
    def edit(data):
        data["disks"][1]["blades"][key] = value
    return edit


def test_stage_2_by_number_is_the_second_disk_entry_of_the_file(tmp_path):
    compressor = load_system("compressor")
    from_file = load_system(_edited_file(tmp_path, "compressor", _set_stage2_blade("count", 28)))
    assert compressor.replace("stages[2].blades.count", 28) == from_file
    assert compressor.replace("disks[1].blades.count", 28) == from_file     # the file's 0-based form keeps its meaning
    assert from_file.stages[1].blades.count == 28 and from_file.stages[0].blades.count == 24


def test_a_stage_disk_and_casing_by_number(tmp_path):
    compressor = load_system("compressor")

    def edit(data):
        data["disks"][0]["radius"] = 0.145
        data["disks"][1]["casing"]["kx"] = 3.0e7
    from_file = load_system(_edited_file(tmp_path, "compressor", edit))
    assert compressor.replace(**{"stages[1].disk.radius": 0.145, "stages[2].casing.kx": 3.0e7}) == from_file


def test_one_stage_system_stage_1_is_the_top_level_blades(tmp_path):
    rig = load_system("test-rig")

    def edit(data):
        data["blades"]["count"] = 12
    assert rig.replace("stages[1].blades.count", 12) == load_system(_edited_file(tmp_path, "test-rig", edit))


def test_a_value_refused_by_stage_number_is_refused_as_the_file_refuses_it(tmp_path):
    with pytest.raises(ConfigError) as from_file:
        load_system(_edited_file(tmp_path, "compressor", _set_stage2_blade("length", 0.2)))
    with pytest.raises(ConfigError) as by_stage:
        load_system("compressor").replace("stages[2].blades.length", 0.2)
    assert (by_stage.value.field, str(by_stage.value)) == (from_file.value.field, str(from_file.value))
    assert by_stage.value.field == "disks[1].blades.length"


@pytest.mark.parametrize("path, says", [
    ("stages[0].blades.count", "stages are numbered from 1"),
    ("stages[3].blades.count", "a stage number from 1 to 2"),
    ("stages[2]", "a field of the stage"),
    ("stages[2].shaft.material", 'N from 1'),
])
def test_stage_paths_that_name_no_stage_field_are_refused_saying_which_is_which(path, says):
    with pytest.raises(ConfigError) as caught:
        load_system("compressor").replace(path, 28)
    assert caught.value.field == path and says in str(caught.value)
    if "number" in says:
        assert "stage 1 = disks[0].blades, stage 2 = disks[1].blades" in str(caught.value)


def test_one_field_named_both_ways_in_one_call_is_refused():
    with pytest.raises(ConfigError, match=r"names the same field \(disks\[1\]\.blades\.count"):
        load_system("compressor").replace(**{"stages[2].blades.count": 28, "disks[1].blades.count": 26})
