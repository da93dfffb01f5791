"""Print the README's generated tables (parameters, HDF5 datasets, derived attributes).

    python3 tools/readme_tables.py            # print them
    python3 tools/readme_tables.py --write    # replace them in README.md, between the markers

tests/test_docs.py checks that README.md contains exactly this text, so the README cannot
drift from lib/params.py and lib/h5schema.py.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from lib import h5schema, params  # noqa: E402


def tables():
    rows = [params.markdown_table(), "",
            "| dataset | shape | unit | meaning |", "|---|---|---|---|"]
    rows += [f"| `/{k}` | {s} | {u} | {m} |" for k, (s, u, m) in h5schema.DATASETS.items()]
    rows += ["", "Schema 2: the flow summary (`/summary`, scalar datasets, lib.summary) and the final "
             "configuration (`/final`):", "", "| dataset | shape | unit | meaning |", "|---|---|---|---|"]
    rows += [f"| `/summary/{k}` | 1 | {u} | {m} |" for k, (u, m) in h5schema.SUMMARY.items()]
    rows += [f"| `/{k}` | {s or 1} | {u} | {m} |" for k, (s, u, m) in h5schema.FINAL.items()]
    rows += ["", "| root attribute | unit | meaning |", "|---|---|---|"]
    rows += [f"| `{k}` | {u} | {m} |" for k, (u, m) in h5schema.DERIVED.items()]
    rows += ["", "θ-ramp parameters (`yade_scripts/ramp.py`):", "",
             params.markdown_table(params.RAMP_SPEC)]
    rows += ["", "θ-ramp result datasets (root attribute `kind` = 'theta ramp'):", "",
             "| dataset | shape | unit | meaning |", "|---|---|---|---|"]
    rows += [f"| `/{k}` | {s} | {u} | {m} |" for k, (s, u, m) in h5schema.RAMP_DATASETS.items()]
    return "\n".join(rows)


BEGIN, END = "<!-- tables:begin -->\n", "\n<!-- tables:end -->"


def write_readme(path):
    text = open(path).read()
    head, rest = text.split(BEGIN, 1)
    tail = rest.split(END, 1)[1]
    with open(path, "w") as f:
        f.write(head + BEGIN + tables() + END + tail)


if __name__ == "__main__":
    if sys.argv[1:] == ["--write"]:
        write_readme(os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                  "README.md"))
    else:
        print(tables())
