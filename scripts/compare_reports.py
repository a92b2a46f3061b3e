"""Compare two batch reports number for number: python scripts/compare_reports.py A B [--tol 1e-9]."""

from phong_tools.batch.diff import main

if __name__ == "__main__":
    raise SystemExit(main())
