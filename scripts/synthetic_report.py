"""A synthetic batch report of any size, to open and time the page at scale (phong_tools.batch.synthetic)."""

from phong_tools.batch.synthetic import main

if __name__ == "__main__":
    raise SystemExit(main())
