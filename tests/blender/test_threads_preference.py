"""The "Threads" preference caps the engine's threads (preferences.py, ops_subdiv/threads.py)."""

import bpy
import pytest

from subdivision_shading import preferences
from subdivision_shading.ops_subdiv import threads


@pytest.fixture
def prefs(addon):
    """The add-on's preferences, as when it is enabled (the tests only register it)."""
    entry = bpy.context.preferences.addons.new()
    entry.module = addon.__name__
    before = threads.max_threads()
    yield entry.preferences
    threads.set_max_threads(before)
    bpy.context.preferences.addons.remove(entry)


def test_setting_threads_caps_the_engine(prefs):
    prefs.threads = 1
    assert threads.max_threads() == 1


def test_zero_threads_gives_every_core(prefs):
    prefs.threads = 3
    prefs.threads = 0
    assert threads.max_threads() == threads.cpu_count()


def test_threads_default_to_every_core(prefs):
    assert prefs.threads == 0


def test_register_applies_the_stored_thread_count(prefs):
    prefs.threads = 1
    preferences.unregister()  # back to every core
    preferences.register()  # as Blender does on start-up, with the preference stored
    assert threads.max_threads() == 1


def test_unregister_gives_every_core_back(prefs):
    prefs.threads = 1
    preferences.unregister()
    try:
        assert threads.max_threads() == threads.cpu_count()
    finally:
        preferences.register()
