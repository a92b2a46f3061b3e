"""The add-on's packaging and GUI drivers: the installable zips (addon_build), screenshots of the
add-on in Blender's UI (addon_screenshot) and the render engine driven in Blender's real UI
(engine_gui)."""
