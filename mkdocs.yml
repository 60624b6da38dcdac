site_name: logmppi-gym
site_description: MPPI and log-MPPI controllers and the Gymnasium environments of the log-MPPI paper
repo_name: logmppi-gym
docs_dir: docs
strict: true
exclude_docs: |
  _scripts/
  notebooks/_build.py
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    - scheme: default
      primary: indigo
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.arithmatex:
      generic: true
plugins:
  - search
  # The notebooks with their committed outputs (the test suite runs them).
  - mkdocs-jupyter:
      execute: false
      include: ["*.ipynb"]
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            # "a, b: ..." documents two parameters at once, which griffe reads as one name.
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            members_order: source
            merge_init_into_class: true
            separate_signature: true
nav:
  - Home: index.md
  - Installation: installation.md
  - Quickstart: quickstart.md
  - Environments:
      - environments/index.md
      - CartPoleSwingUp-v0: environments/CartPoleSwingUp-v0.md
      - ClutteredNav-v0: environments/ClutteredNav-v0.md
      - ForestNav-v0: environments/ForestNav-v0.md
      - IndoorNav-v0: environments/IndoorNav-v0.md
      - PedestrianCorridor-v0: environments/PedestrianCorridor-v0.md
      - BARN-v0: environments/BARN-v0.md
  - Agents:
      - agents.md
      - Presets: presets.md
      - Samplers: samplers.md
  - Guidance (global path, path critics): guidance.md
  - Your own task: your-own-task.md
  - Reproducing the paper:
      - reproducing/index.md
      - Cartpole swing-up: reproducing/cartpole.md
      - Figures 3 to 7: reproducing/figures.md
      - Table I: reproducing/table1.md
      - Table I, Scenario 1 sweep: reproducing/scenario1.md
      - Table I ablation: reproducing/ablation.md
      - Tables II and III: reproducing/tables2-3.md
      - Pedestrian corridor: reproducing/corridor.md
  - Outside benchmarks:
      - BARN challenge: benchmarks/barn.md
  - Notebooks:
      - Quick start: notebooks/quickstart.ipynb
      - Navigation in an unknown world: notebooks/navigation_unknown_world.ipynb
      - Your own task: notebooks/your_own_task.ipynb
      - RL against MPPI: notebooks/rl_against_mppi.ipynb
      - A sweep: notebooks/sweep.ipynb
  - RL baselines: rl.md
  - Runs at scale: scale.md
  - Speed: speed.md
  - Testing: testing.md
  - Equations: equations.md
  - Design: design.md
  - API reference: api.md
  - Lab notes: lab-notes.md
