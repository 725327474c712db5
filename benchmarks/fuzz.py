"""Issue 19: the fuzzers of ``test/test_fuzz.py`` for longer (config loader, PointCloud2).

    python benchmarks/fuzz.py [--examples 5000]

Each target runs ``--examples`` inputs drawn by hypothesis; an input that ends in anything but
one of our errors or success is a failure, shown shrunk. The closing line counts the inputs.
"""

import argparse
import os
import sys
import traceback
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--examples', type=int, default=5000)
    args = parser.parse_args()
    os.environ['LIDARTUNE_FUZZ_EXAMPLES'] = str(args.examples)
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'test'))
    import test_fuzz
    failures = 0
    for target in (test_fuzz.test_config_loader_raises_only_config_errors,
                   test_fuzz.test_each_config_key_alone_raises_only_config_errors,
                   test_fuzz.test_pointcloud_decoding_raises_only_our_errors):
        try:
            target()
        except Exception:  # noqa: BLE001 - hypothesis re-raises the shrunk failing input
            failures += 1
            traceback.print_exc(limit=1)
    tried = test_fuzz.TRIED
    print(', '.join(f'{name}: {n} inputs' for name, n in tried.items()))
    print(f'fuzz: {sum(tried.values())} inputs tried, {failures} targets failed')


if __name__ == '__main__':
    main()
