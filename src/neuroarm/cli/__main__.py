"""``python -m neuroarm.cli``: the ``neuroarm`` console script."""

from neuroarm.cli import main

if __name__ == "__main__":
    main()
