"""Measure the bounds reported in docs/robustness.md (phong_tools.studies.robustness).

    python scripts/robustness.py            # prints the measured table
    python scripts/robustness.py --write    # also replaces the 'measured' section of docs/robustness.md
"""

from phong_tools.studies.robustness import main

if __name__ == "__main__":
    main()
