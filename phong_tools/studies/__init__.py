"""The studies that write docs/ and its figures: the fit study (docs/phong-vs-blender.md), the
course against OpenGL figures, robustness bounds, convergence, the README's figures, and the
generated-section helper they share (doc_sections)."""
