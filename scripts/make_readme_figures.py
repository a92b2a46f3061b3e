"""Regenerate the pictures the README shows (phong_tools.studies.readme_figures).

    .venv/bin/python scripts/make_readme_figures.py                 # renders and heat maps
    .venv/bin/python scripts/make_readme_figures.py --report DIR    # + a screenshot of DIR/index.html
"""

from phong_tools.studies.readme_figures import main

if __name__ == "__main__":
    raise SystemExit(main())
