"""results/config.used.yaml: the configuration that determined the run's results, for the record.

Run by the ``used_config`` rule (workflow/rules/aggregate.smk) with the rule's interpreter:
``python used_config.py --config-json JSON --out PATH``. JSON is every key some step reads,
validated and merged (``cmoffset.steps.provenance.run_config``, canonical JSON); it is written
as YAML under a comment line that gives its digest. No step reads the file.
"""

from __future__ import annotations

import argparse
import json

import yaml

from cmoffset.atomic import write_text_atomic
from cmoffset.steps import provenance as prov


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config-json", required=True, help="the run's result-determining config (JSON)")
    parser.add_argument("--out", required=True, help="the YAML file written")
    args = parser.parse_args(argv)
    used = json.loads(args.config_json)
    write_text_atomic(args.out, f"# cmoffset: the configuration that determined these results "
                                f"(config digest {prov.digest(used)})\n"
                                + yaml.safe_dump(used, sort_keys=False))


if __name__ == "__main__":
    main()
