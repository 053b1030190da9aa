# pickplace — one target per stage. `make demo` and `make test` set themselves up from nothing.
PY      := .venv/bin/python
VENV    := .venv/.installed
PYFLAGS ?=

.PHONY: install demo test lint docs docs-serve data train table1 cnn real extract bench sim2real detect cell tb clean

install: $(VENV)

# The stamp is rebuilt only when pyproject.toml changes, so `make test` stays fast after the first run.
$(VENV): pyproject.toml
	python3.11 -m venv .venv
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dev]'
	touch $(VENV)

# The whole flow on the built-in data (pickplace/demo.py), then its Table 2 copied to where the
# predict page shows it.
demo: $(VENV)
	$(PY) -m pickplace.demo $(PYFLAGS)
	cp experiments/demo/scenes_eval/table2.md experiments/results/table2_synthetic.md
	cp experiments/demo/scenes_eval/table2.png experiments/results/figures/table2_synthetic.png

# The suite on every core (pytest-xdist) and, beside it in a process of its own, the tests marked
# `alone` one at a time: they time an abort or a kill against a moving arm, so the parallel part
# runs niced and they get a core whenever they wake (they mostly wait on the arm). Their report
# follows the parallel part's. ALONE names the files that hold them (collecting only those saves
# ~15 s; tests/test_makefile.py checks the list). `pytest` by itself runs everything one at a time.
ALONE = tests/studio/test_cell.py tests/studio/test_cell_browser.py tests/studio/test_calibrate_page.py tests/test_deploy.py
# PICKPLACE_TESTS_SHARED: one folder for both parts, so an export one of them built is not built
# again by the other (tests/conftest.py built_once); removed when they end, Ctrl-C included.
# Ctrl-C reaches both parts already (one process group), so the INT trap only waits for the
# alone part's cleanup (a second interrupt would cut it short); a TERM is passed on to it.
test: $(VENV)
	$(PY) -m ruff check pickplace tests benchmarks
	shared=$$(mktemp -d) && trap 'rm -rf "$$shared"' EXIT && export PICKPLACE_TESTS_SHARED=$$shared && \
	{ $(PY) -m pytest -m alone $(ALONE) > $$shared/alone.log 2>&1 & } && alone=$$! && \
	trap 'wait $$alone; cat "$$shared/alone.log"; exit 130' INT && \
	trap 'kill -INT $$alone 2>/dev/null; wait $$alone; cat "$$shared/alone.log"; exit 143' TERM && \
	nice -n 10 $(PY) -m pytest -n auto --dist worksteal -m "not alone"; par=$$?; \
	wait $$alone; rc=$$?; echo "--- beside it, the tests marked alone:"; cat $$shared/alone.log; \
	[ $$par = 0 ] && [ $$rc = 0 ]

lint: $(VENV)
	$(PY) -m ruff check pickplace tests benchmarks

# The manual as a site (mkdocs.yml, docs/): --strict fails on a broken link or anchor, a page left
# out of the nav or an included results file that is missing. CI builds it; docs-serve shows it
# at http://127.0.0.1:8000/ while you edit.
docs: $(VENV)
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs build --strict --quiet

docs-serve: $(VENV)
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs serve --dev-addr 127.0.0.1:8000

# The built-in synthetic workspaces (look=paper, the default, and look=tray), each with a montage,
# an annotated scene, and the gap to the real photos: their crops side by side and body sizes.
data: $(VENV)
	$(PY) -m pickplace.data.synth $(PYFLAGS)
	$(PY) -m pickplace.data.preview root=data/synthetic out=data/synthetic/preview
	$(PY) -m pickplace.data.gap synth=data/synthetic real=../shared/data/partscounter out=data/synthetic/preview
	$(PY) -m pickplace.data.synth look=tray $(PYFLAGS)
	$(PY) -m pickplace.data.preview root=data/tray out=data/tray/preview
	$(PY) -m pickplace.data.gap synth=data/tray real=../shared/data/partscounter out=data/tray/preview

# One training run on the built-in default: 5-fold CV + a final model (experiments/runs/...).
train: $(VENV)
	$(PY) -m pickplace.train model=mlp hidden=25 $(PYFLAGS)

# Table 1: the paper's protocol (configs/experiment/table1.yaml: 10 configurations x 5 folds + the
# final models, 2 x 20000 GD steps, the paper's blob crops) on the synthetic default, then on
# partscounter's label-box crops (when present). Fixed sweep folders, so a killed run resumes;
# the tables are copied to experiments/results/.
# partscounter has 4x the crops: 10000 steps keep its table to ~5 min here (the paper's 2 x 20000: ~18 min).
PC_STEPS := optim.iters=10000 optim.passes=1
table1: $(VENV)
	$(PY) -m pickplace.train -m +experiment=table1 progress=false
	cp experiments/table1/synthetic/table1.md experiments/results/table1_synthetic.md
	cp experiments/table1/synthetic/table1.csv experiments/results/table1_synthetic.csv
	@if [ -d ../shared/data/partscounter ]; then \
	  $(PY) -m pickplace.train -m +experiment=table1 data=partscounter data.audit=null data.crops=labels $(PC_STEPS) hydra.sweep.dir=experiments/table1/partscounter_10k progress=false && \
	  cp experiments/table1/partscounter_10k/table1.md experiments/results/table1_partscounter.md && \
	  cp experiments/table1/partscounter_10k/table1.csv experiments/results/table1_partscounter.csv; \
	else echo "table1: ../shared/data/partscounter absent; skipped the real-photo table"; fi

# Beyond the paper on the synthetic default: the small CNN on both crop kinds (label box and blob
# of every object), exported to checkpoints/cnn, run on the scenes and on their label boxes.
CNN_RUN := experiments/runs/synthetic_cnn
cnn: $(VENV)
	$(PY) -m pickplace.train model=cnn optim=adam data.crops=both hydra.run.dir=$(CNN_RUN) progress=false
	$(PY) -m pickplace.export run=$(CNN_RUN) out=checkpoints/cnn
	$(PY) -m pickplace.predict weights=checkpoints/cnn source=data/synthetic split=scenes out=experiments/cnn/scenes.jsonl
	$(PY) -m pickplace.predict weights=checkpoints/cnn source=data/synthetic split=scenes detector=labels out=experiments/cnn/labels.jsonl
	$(PY) -m pickplace.evaluate predictions=experiments/cnn/scenes.jsonl source=data/synthetic split=scenes out=experiments/cnn/scenes_eval
	$(PY) -m pickplace.evaluate predictions=experiments/cnn/labels.jsonl source=data/synthetic split=scenes out=experiments/cnn/labels_eval
	cp experiments/cnn/scenes_eval/table2.md experiments/results/table2_synthetic_cnn.md
	cp experiments/cnn/labels_eval/table2.md experiments/results/table2_synthetic_cnn_labels.md

# The same on real photos: train on partscounter's label boxes, their blobs and the blobs on no box
# (negatives for the class each frame labels: the reject class) with a fifth of the capture runs held
# out, export, and run the exported model on the held-out frames (robust pipeline and label boxes).
# 60 Adam epochs on the ~5000 crops (4x the label boxes alone): chosen over 30 by the CV recall at
# the reject's 95 % precision (CAP 87.1 / RES 81.1 % against 76.4 / 84.8 %), not by the held-out runs.
REAL_MODEL := model=cnn optim=adam optim.epochs=60
REAL_RUN := experiments/runs/partscounter_holdout
PC       := ../shared/data/partscounter
# Trained on the audited labels (data/audits/partscounter.audit.json, data=partscounter's default)
# and scored both on them and on the labels as shipped. The other training, on the labels as
# shipped: make real REAL_LABELS=shipped (its own run, export and outputs, tagged _shipped).
REAL_LABELS ?= audited
PC_AUDIT := data/audits/partscounter.audit.json
ifeq ($(REAL_LABELS),shipped)
REAL_TRAIN := data.audit=null
REAL_TAG   := _shipped
else
REAL_TRAIN :=
REAL_TAG   :=
endif
REAL_OUT := experiments/real$(REAL_TAG)
REAL_X   := checkpoints/partscounter$(REAL_TAG)
real: $(VENV)
	@test -d $(PC) || { echo "real: $(PC) absent (real photos are kept outside the project)"; exit 2; }
	$(PY) -m pickplace.train data=partscounter data.holdout=0.2 $(REAL_TRAIN) $(REAL_MODEL) hydra.run.dir=$(REAL_RUN)$(REAL_TAG) progress=false
	$(PY) -m pickplace.export run=$(REAL_RUN)$(REAL_TAG) out=$(REAL_X)
	$(PY) -m pickplace.predict weights=$(REAL_X) source=$(PC) split=train only=$(REAL_RUN)$(REAL_TAG)/holdout.txt out=$(REAL_OUT)/holdout.jsonl save_images=true
	$(PY) -m pickplace.predict weights=$(REAL_X) source=$(PC) split=train only=$(REAL_RUN)$(REAL_TAG)/holdout.txt detector=labels out=$(REAL_OUT)/holdout_labels.jsonl
	$(PY) -m pickplace.predict weights=$(REAL_X) source=$(PC) split=train only=$(REAL_RUN)$(REAL_TAG)/holdout.txt detector=labels audit=$(PC_AUDIT) out=$(REAL_OUT)/holdout_labels_audited.jsonl
	$(PY) -m pickplace.evaluate predictions=$(REAL_OUT)/holdout.jsonl source=$(PC) split=train only=$(REAL_RUN)$(REAL_TAG)/holdout.txt out=$(REAL_OUT)/holdout_eval
	$(PY) -m pickplace.evaluate predictions=$(REAL_OUT)/holdout.jsonl source=$(PC) split=train only=$(REAL_RUN)$(REAL_TAG)/holdout.txt audit=$(PC_AUDIT) out=$(REAL_OUT)/holdout_eval_audited
	$(PY) -m pickplace.evaluate predictions=$(REAL_OUT)/holdout_labels.jsonl source=$(PC) split=train only=$(REAL_RUN)$(REAL_TAG)/holdout.txt out=$(REAL_OUT)/holdout_labels_eval
	$(PY) -m pickplace.evaluate predictions=$(REAL_OUT)/holdout_labels_audited.jsonl source=$(PC) split=train only=$(REAL_RUN)$(REAL_TAG)/holdout.txt audit=$(PC_AUDIT) out=$(REAL_OUT)/holdout_labels_eval_audited
	cp $(REAL_OUT)/holdout_eval/table2.md experiments/results/table2_partscounter_holdout$(REAL_TAG).md
	cp $(REAL_OUT)/holdout_eval_audited/table2.md experiments/results/table2_partscounter_holdout$(REAL_TAG)_scored_audited.md
	cp $(REAL_OUT)/holdout_labels_eval/table2.md experiments/results/table2_partscounter_holdout$(REAL_TAG)_labels.md
	cp $(REAL_OUT)/holdout_eval_audited/pr.png experiments/results/figures/pr_partscounter_holdout$(REAL_TAG).png
	$(PY) benchmarks/real_labels.py --out experiments/results/real_labels.md

# Detections JSONL for the synthetic scenes, with annotated images and the paper's stage pictures.
extract: $(VENV)
	$(PY) -m pickplace.extract source=data/synthetic extractor=robust out=experiments/extract/scenes.jsonl save_images=true debug=true

# The speed and accuracy benchmarks that run in minutes (train.py --both: most of an hour on a
# slow day), each printed side by side with its baseline. The long ones are their own targets:
# make table1, cnn, real, sim2real, detect, cell (and benchmarks/teach.py, train_choices.py);
# docs/figures.md lists every figure with its command.
# predict and deploy need an export: the demo's (made by `make demo` when missing).
bench: $(VENV) checkpoints/demo/pickplace.json
	$(PY) benchmarks/synth.py
	$(PY) benchmarks/canny_agreement.py
	$(PY) benchmarks/extract.py
	$(PY) benchmarks/extract_accuracy.py --extractor both --dataset both
	$(PY) benchmarks/train.py --both
	$(PY) benchmarks/predict.py
	$(PY) benchmarks/lean_install.py
	@if [ -f checkpoints/partscounter/pickplace.json ]; then $(PY) benchmarks/predict.py --weights checkpoints/partscounter; fi
	taskset -c 0 $(PY) benchmarks/deploy.py
	$(PY) benchmarks/calibrate.py --tilt 10
	$(PY) benchmarks/studio.py --out experiments/results/studio.md
	$(PY) benchmarks/preprocess.py
	$(PY) benchmarks/seeds.py
	@if [ -d $(PC) ] && [ -f data/tray/data.yaml ]; then $(PY) benchmarks/gap.py; fi
	@if [ -d $(PC) ]; then $(PY) benchmarks/audit.py; fi

# Sim-to-real transfer: the paper's MLP and the small CNN trained on synthetic look=paper, on the
# tray look, on the real frames and on tray + real, each tested on the real label boxes (all, and
# the held-out capture runs), beside the robust extractor's found rate on tray vs real frames.
# One final model per row, no CV; ~10 min on 2 free cores (far longer when they are shared).
# Needs ../shared/data/partscounter.
sim2real: $(VENV)
	$(PY) benchmarks/sim2real.py --out experiments/results/sim2real.md

# The learned detector against the robust extractor: the robust extractor + CNN
# (tray + real, 3-fold CV), heatnet (task=detect) and heatnet's boxes relabelled by that CNN, each
# trained, exported and run by predict/evaluate on the held-out real capture runs and the tray
# scenes. Run folders under experiments/detect/ (a finished training is reused on a rerun);
# ~45 min on 2 free cores. Then what heatnet gets wrong, from the same detections (~1 min).
# Needs ../shared/data/partscounter.
detect: $(VENV)
	$(PY) benchmarks/detect.py --folds 3 --out experiments/results/detect.md
	$(PY) benchmarks/detect_errors.py

# The physical cell: the 32 synthetic scenes sorted in the pybullet world (oriented
# and fixed-yaw grips) and the point world, with the demo export (passes=3) and with true
# detections; grasps per part kind, disturbed parts, wall and simulated time per scene, and the
# tilted-camera calibration table. ~45 min on 2 free cores. Needs `make data` and `make demo`.
cell: $(VENV) checkpoints/demo/pickplace.json
	$(PY) benchmarks/cell.py --out experiments/results/cell.md

checkpoints/demo/pickplace.json: | $(VENV)
	$(PY) -m pickplace.demo $(PYFLAGS)

# TensorBoard on this machine only (127.0.0.1, as the studio); to share it on a trusted network,
# `make tb TB_HOST=0.0.0.0` (TensorBoard has no login: anyone who reaches the port sees every run).
TB_HOST ?= 127.0.0.1
tb: $(VENV)
	$(PY) -m tensorboard.main --logdir experiments --host $(TB_HOST)

clean:
	rm -rf data/synthetic data/cache checkpoints/demo experiments/runs experiments/sweeps experiments/extract experiments/demo experiments/cnn experiments/real outputs multirun site build .pytest_cache .ruff_cache
