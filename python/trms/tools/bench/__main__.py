"""``python -m trms.tools.bench``: the bench command on its own."""

from trms.tools.bench import main

if __name__ == "__main__":
    raise SystemExit(main())
