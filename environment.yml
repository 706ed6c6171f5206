# The same environment as `make setup`, for conda users:
#   conda env create -f environment.yml && conda activate invland
# Install torch==2.13.0 as a CPU build before anything else (PyTorch's CPU wheel index); a
# plain `torch` request from another package would pull a multi-GB CUDA build.
name: invland
channels:
  - conda-forge
dependencies:
  - python=3.11  # tested; every locked package also has wheels for 3.12 and 3.13
  - pip
  - pip:
      - torch==2.13.0
      - -r requirements.lock
      - -e .
