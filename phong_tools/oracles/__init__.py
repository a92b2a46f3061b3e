"""Independent references the product is checked against: Mesa's fixed-function OpenGL (gl_mesa,
opengl_cases), closed-form float64 renders (reference), the stability cases and their scenes
(stability*, simple_scenes), and the parity, precision and toon probes against Blender
(parity, precision_probe, toon_parity, blender_scenes)."""
