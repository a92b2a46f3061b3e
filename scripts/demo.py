"""`make demo`: the batch comparison over blend_scenes/ (phong_tools.demo)."""

from phong_tools.demo import main

if __name__ == "__main__":
    raise SystemExit(main())
