"""The key reference tables in docs/ are generated from the readers (scripts/gen-docs.sh) and
list every key the readers declare (issue 15, item 2):
  - regenerating them gives the committed files, so they are never stale;
  - every key name a reader reads in the source (ConfigReader's typed reads in sim/, detect/ and
    apps/pipeline/) appears in one of the tables, so a key no example reaches is still listed
    (tests/docs_keys/ holds configs for the branches the examples miss).

Run by ctest with PHOTONGATE_BINARY set:
  PHOTONGATE_BINARY=build/release/apps/photongate /usr/bin/python3 tests/python/test_docs_keys.py -v
"""
import glob
import os
import re
import subprocess
import tempfile
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BINARY = os.environ.get("PHOTONGATE_BINARY", os.path.join(ROOT, "build", "release", "apps", "photongate"))
TABLES = ("scene-keys.md", "detector-keys.md", "pipeline-keys.md", "study-keys.md", "cube-schema.md")
READS = re.compile(r'(?:\.|->)(?:si|seconds|meters|radians|joules|number|integer|boolean|string|choice|'
                   r'vec3|numbers|path|child|optional_child|objects|optional)\(\s*"([a-z_0-9]+)"')
# Which sources read which file's keys, and the table that must list them.
READERS = {"scene-keys.md": ("sim/**/*.cpp",), "detector-keys.md": ("detect/detector.cpp",),
           "pipeline-keys.md": ("apps/pipeline/pipeline.cpp",),
           "study-keys.md": ("apps/pipeline/study.cpp",)}


def source_keys(patterns):
    keys = set()
    for pattern in patterns:
        for path in glob.glob(os.path.join(ROOT, pattern), recursive=True):
            with open(path, encoding="utf-8") as f:
                keys.update(READS.findall(f.read()))
    return keys


class DocsKeys(unittest.TestCase):
    def test_tables_are_generated_and_list_every_key(self):
        with tempfile.TemporaryDirectory() as tmp:
            subprocess.run(["bash", os.path.join(ROOT, "scripts", "gen-docs.sh"), tmp], check=True,
                           capture_output=True, env=dict(os.environ, PHOTONGATE_BINARY=BINARY))
            documented = {}
            for name in TABLES:
                with open(os.path.join(tmp, name), encoding="utf-8") as f:
                    fresh = f.read()
                with open(os.path.join(ROOT, "docs", name), encoding="utf-8") as f:
                    self.assertEqual(f.read(), fresh, f"docs/{name} is stale: run scripts/gen-docs.sh")
                documented[name] = set()
                for path in re.findall(r"^\| `([^`]+)` \|", fresh, re.M):
                    documented[name].update(p for p in re.split(r"[.\[\]]+", path) if p)
        total = 0
        for table, patterns in READERS.items():
            keys = source_keys(patterns)
            total += len(keys)
            missing = sorted(keys - documented[table])
            self.assertEqual(missing, [], f"keys its readers read but docs/{table} lacks")
        self.assertGreater(total, 120)  # the scan finds the readers


if __name__ == "__main__":
    unittest.main()
