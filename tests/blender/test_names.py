"""The UI's enum items, setting names and attribute names agree with the engine."""

import bpy  # before numpy

import pytest

from subdivision_shading import names
from subdivision_shading.ops_subdiv import CHOICES, Settings
from subdivision_shading.ops_subdiv.facevarying import UV_SMOOTH
from subdivision_shading.properties import SettingsMixin, SubdivisionShadingProperties


def operator_enum_identifiers(addon):
    rna = bpy.ops.object.subdivision_shading.get_rna_type()
    return {prop.identifier: {item.identifier for item in prop.enum_items}
            for prop in rna.properties if prop.type == 'ENUM'}


@pytest.mark.parametrize("setting", sorted({*CHOICES, "uv_smooth"}))
def test_the_operator_s_enum_items_are_the_engine_s_choices(addon, setting):
    engine = set(CHOICES.get(setting, UV_SMOOTH if setting == "uv_smooth" else ()))
    assert operator_enum_identifiers(addon)[setting] == engine


@pytest.mark.parametrize("setting", sorted({*CHOICES, "uv_smooth"}))
def test_the_stored_settings_enum_items_are_the_engine_s_choices(addon, setting):
    prop = SubdivisionShadingProperties.bl_rna.properties[setting]
    assert {item.identifier for item in prop.enum_items} == set(names.ENGINE_CHOICES[setting])


def test_setting_names_are_the_declared_properties_in_order():
    assert names.SETTING_NAMES == tuple(SettingsMixin.__annotations__)


def test_every_engine_setting_is_a_declared_property():
    assert set(Settings.names()) <= set(names.SETTING_NAMES)


def test_enum_items_refuse_a_choice_the_engine_lacks(monkeypatch):
    monkeypatch.setitem(names.ENGINE_CHOICES, "geometry", ("SMOOTH",))
    with pytest.raises(KeyError, match="geometry"):
        names.enum_items("geometry")
