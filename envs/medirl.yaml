# Conda environment of every rule (snakemake --sdm conda).  Same pins as .ci/run
# and the development venv; torch comes as the CPU build from PyTorch's index
# (on a GPU node, drop the extra index line to get the CUDA build of the same version).
name: medirl
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python=3.11
  - pip
  - pip:
      - --extra-index-url https://download.pytorch.org/whl/cpu
      - torch==2.13.0
      - numpy==2.4.6
      - pandas==3.1.2
      - scipy==1.17.1
      - matplotlib==3.11.2
      - seaborn==0.13.2
      - jinja2==3.1.6
      - pyyaml==6.0.4
      - jsonschema==4.26.0
      - tqdm==4.70.1
      - snakemake==9.27.1
# The medirl package itself is installed from the working tree by
# envs/medirl.post-deploy.sh, which Snakemake runs inside the new environment.
