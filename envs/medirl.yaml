# Conda environment of every rule (snakemake --sdm conda).  GENERATED from
# envs/requirements.lock by envs/sync_env.py: edit the lock, then run the script.
# torch comes as the CPU build from PyTorch's index (on a GPU node, drop the
# extra index line to get the CUDA build of the same version).
name: medirl
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python=3.11
  - pip
  - pip:
      - --extra-index-url https://download.pytorch.org/whl/cpu
      - annotated-types==0.8.0
      - argparse-dataclass==2.0.0
      - attrs==26.1.0
      - certifi==2026.10.19.post1
      - charset-normalizer==3.5.3
      - conda-inject==1.3.2
      - ConfigArgParse==1.10.2
      - connection_pool==0.0.3
      - contourpy==1.3.3
      - cycler==0.12.1
      - docutils==0.22.4
      - dpath==2.2.0
      - fastjsonschema==2.22.3
      - filelock==4.6.1
      - fonttools==4.69.1
      - fsspec==2026.9.0
      - gitdb==4.0.12
      - GitPython==3.2.1
      - greenlet==3.5.6
      - humanfriendly==10.1
      - hypothesis==6.173.2
      - idna==3.22
      - immutables==0.21
      - iniconfig==2.3.1
      - Jinja2==3.1.6
      - jsonschema-specifications==2025.9.1
      - jsonschema==4.26.0
      - jupyter_core==5.9.1
      - kiwisolver==1.5.1
      - MarkupSafe==3.0.4
      - matplotlib==3.11.2
      - mpmath==1.3.0
      - nbformat==5.11.1
      - networkx==3.6.1
      - numpy==2.4.6
      - packaging==25.0
      - pandas==3.1.2
      - pillow==13.0.0
      - platformdirs==4.15.0
      - pluggy==1.7.0
      - psutil==7.2.2
      - PuLP==3.3.2
      - pydantic==2.14.4
      - pydantic_core==2.50.5
      - Pygments==2.21.0
      - pyparsing==3.3.3
      - pytest==9.2.0
      - python-dateutil==4.0.0
      - PyYAML==6.0.4
      - referencing==0.37.0
      - requests==2.34.2
      - rpds-py==2026.9.1
      - scipy==1.17.1
      - seaborn==0.13.2
      - setuptools==84.2.1
      - smart_open==7.7.1
      - smmap==5.0.3
      - snakemake-interface-common==1.23.0
      - snakemake-interface-executor-plugins==9.4.0
      - snakemake-interface-logger-plugins==2.1.0
      - snakemake-interface-report-plugins==1.3.0
      - snakemake-interface-scheduler-plugins==2.0.2
      - snakemake-interface-storage-plugins==4.4.1
      - snakemake==9.27.1
      - sortedcontainers==2.4.0
      - SQLAlchemy==2.0.59
      - sqlmodel==0.0.37
      - sympy==1.14.0
      - tabulate==0.10.0
      - tenacity==9.2.1
      - throttler==1.2.3
      - torch==2.13.0
      - tqdm==4.70.1
      - traitlets==5.16.1
      - typing-inspection==0.4.5
      - typing_extensions==4.16.0
      - tzdata==2026.6
      - urllib3==2.8.1
      - wrapt==2.5.2
      - yte==1.9.4
# The medirl package itself is installed from the working tree by
# envs/medirl.post-deploy.sh, which Snakemake runs inside the new environment
# (then pip check).
