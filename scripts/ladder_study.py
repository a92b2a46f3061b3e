"""The study docs/what-each-approximation-costs.md: the ladder on the bundled scenes and the corpus (phong_tools.studies.ladder_study).

    .venv/bin/python scripts/ladder_study.py                  # run the batches, write the document
    .venv/bin/python scripts/ladder_study.py --from           # rewrite it from the last run's reports
"""

from phong_tools.studies.ladder_study import main

if __name__ == "__main__":
    raise SystemExit(main())
