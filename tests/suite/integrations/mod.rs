//! Integrations with other programs: the Blender add-on (issue 20).

mod blender_addon;
