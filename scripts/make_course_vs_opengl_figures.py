"""Figures and numbers of docs/course-vs-opengl.md (phong_tools.studies.opengl_figures).

    .venv/bin/python scripts/make_course_vs_opengl_figures.py [--out docs/img/course-vs-opengl]
"""

from phong_tools.studies.opengl_figures import main

if __name__ == "__main__":
    raise SystemExit(main())
