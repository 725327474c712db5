"""The fuzzers of ``test/test_fuzz.py`` (config loader, PointCloud2) and
``test/test_fuzz_commands.py`` (every data command's argv) for longer.

    python benchmarks/fuzz.py [--examples 5000] [--command-examples 300]

Each target runs its inputs drawn by hypothesis; an input that ends in anything but one of our
errors or success is a failure, shown shrunk. The closing lines count the inputs, and per
command how many ended in one error line and exit 2.
"""

import argparse
import os
import sys
import traceback
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--examples', type=int, default=5000)
    parser.add_argument('--command-examples', type=int, default=300)
    args = parser.parse_args()
    os.environ['LIDARTUNE_FUZZ_EXAMPLES'] = str(args.examples)
    os.environ['LIDARTUNE_FUZZ_COMMAND_EXAMPLES'] = str(args.command_examples)
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'test'))
    import test_fuzz
    import test_fuzz_commands as commands
    failures = 0
    for target in (test_fuzz.test_config_loader_raises_only_config_errors,
                   test_fuzz.test_each_config_key_alone_raises_only_config_errors,
                   test_fuzz.test_pointcloud_decoding_raises_only_our_errors,
                   commands.test_simulate, commands.test_import_kitti, commands.test_augment,
                   commands.test_evaluate, commands.test_report, commands.test_tune):
        try:
            target()
        except Exception:  # noqa: BLE001 - hypothesis re-raises the shrunk failing input
            failures += 1
            traceback.print_exc(limit=1)
    tried = test_fuzz.TRIED + commands.TRIED
    print(', '.join(f'{name}: {n} inputs' for name, n in tried.items()))
    print(', '.join(f'{name}: {commands.FAILED_AS_EXPECTED[name]} of {n} refused (exit 2, '
                    f'one line)' for name, n in commands.TRIED.items()))
    print(f'fuzz: {sum(tried.values())} inputs tried, {failures} targets failed')


if __name__ == '__main__':
    main()
