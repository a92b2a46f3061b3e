"""Convergence study: a tessellated UV sphere against the analytic sphere (phong_tools.studies.convergence).

    python scripts/convergence.py                 # prints the table
    python scripts/convergence.py --write         # also updates docs/robustness.md and
                                                  # docs/img/convergence.png
"""

from phong_tools.studies.convergence import main

if __name__ == "__main__":
    main()
