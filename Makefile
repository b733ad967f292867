# agri-uav workspace: every target sets up what is missing first (idempotent, fast when done).
SHELL := /bin/bash
ROOT := $(CURDIR)
VENV_PY := $(ROOT)/.venv/bin/python3
ROS_ENV := source $(ROOT)/catkin_ws/devel/setup.bash
# the workspace's command (agri_uav/, installed by make setup): most targets are aliases of one of its commands
AGRI := $(ROS_ENV) && $(ROOT)/.venv/bin/agri-uav
# $(call opt,--flag,VAR): "--flag $(VAR)" when VAR is set; $(call flag,--flag,VAR): "--flag" when VAR is 1 or true
opt = $(if $($(2)),$(1) $($(2)))
flag = $(if $(filter 1 true,$($(2))),$(1))
OUT ?= runs/mission
SCENARIO ?= vineyard_row
POLICY ?= nearest
SEED ?= 10000
SIGMA ?= 0.0
GPS_NOISE ?= 0.0
N ?= 20
AGENT ?= rl
ENV ?= fast
EPISODES ?=
POLICIES ?=
BAG ?= $(OUT)/mission.bag
SEG_DATA := runs/segmentation_dataset
APPEARANCE ?= default
UNET ?= small
# make smoke: the unit tests of the pure modules (concepts, frames, the FCU's rules; no ROS master) and one rostest
# that flies the bridge (takeoff, hover, land over mavros and MAVLink: ~15 s)
SMOKE_TESTS := tests/test_code_size.py tests/test_cli.py \
	$(addprefix catkin_ws/src/uav_common/test/test_,frames.py scenarios.py sensor_messages.py) \
	$(addprefix catkin_ws/src/drone_ml_main/test/test_,allocation.py altitude_control.py drone_state.py episode.py \
		guidance.py mask_analysis.py matching.py names.py params.py perception.py protocol_messages.py summary.py \
		target_memory.py thesis_mode.py travel_model.py) \
	$(addprefix catkin_ws/src/uav_sim_bridge/test/test_,flight_controller.py input_bounds.py lockstep_gate.py \
		mission_items.py px4_params.py px4_rules.py vehicle.py)
SMOKE_ROSTEST := bridge_mavlink

.DEFAULT_GOAL := help
.PHONY: help setup setup-ray build test unit-test smoke lint rostest demo flight-demo clean mission benchmark-missions benchmark dataset \
	train-segmentation train-segmentation-thesis eval-segmentation train-rl eval-rl bench-rl bench-peer render-compare fit-travel-model plots rviz rviz-replay goldens ablation install-check docker-test

help: ## list the targets
	@grep -hE '^[a-zA-Z_-]+:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  make %-16s %s\n", $$1, $$2}'

setup: ## install Debian ROS packages, create the venv, catkin build (idempotent)
	@bash tools/setup.sh

setup-ray: setup ## the optional Ray engine of the benchmark runners (pinned in requirements-ray.txt)
	@$(VENV_PY) -m pip install -q -r requirements-ray.txt

build: setup ## (re)build the catkin workspace
	@true

test: setup ## run every test: pytest (unit and e2e) + rostest integration tests + the install space (what CI runs)
	@bash tools/run_tests.sh

unit-test: setup ## every pytest test not marked e2e: no roslaunch, ROS master or simulator (they fail if called)
	@PYTEST_ONLY=1 PYTEST_MARK="not e2e" NO_ROSLAUNCH=1 bash tools/run_tests.sh

smoke: lint ## before a commit, ~1 min: ruff, the size rules, the pure modules' unit tests, one short bridge flight
	@PYTEST_MARK="not e2e" NO_ROSLAUNCH=1 PYTEST_ARGS="$(SMOKE_TESTS)" ROSTEST_FILTER="$(SMOKE_ROSTEST)" \
		bash tools/run_tests.sh

lint: setup ## ruff over the project's Python (rules: ruff.toml; pinned in requirements.txt)
	@cd $(ROOT) && .venv/bin/ruff check .

rostest: setup ## rostest integration tests only (ROSTEST_FILTER="name1 name2" to pick some)
	@ROSTEST_ONLY=1 bash tools/run_tests.sh

demo: setup ## the vineyard-row mission, seed 10000, headless: runs/demo/ gets summary.json, the bag, plots
	@$(AGRI) mission --scenario vineyard_row --policy nearest --seed 10000 --out runs/demo --rviz

flight-demo: setup ## the basic flight only (takeoff, hover, land through Commander) and what it did
	@$(AGRI) flight-demo --out runs/flight-demo

mission: setup ## one mission: SCENARIO=vineyard_row|scattered POLICY=nearest|optimal|rl|dqn_thesis|dqn_thesis_ros|waypoint SEED SIGMA GPS_NOISE APPEARANCE UNET=small|thesis64 UNET_RUNTIME=torch|onnxruntime THESIS_MODE=1 SWITCHES=a=b,.. RECORD_IMAGES=1 PIPELINE=1 MIN_FREE_MB OUT
	@$(AGRI) mission --scenario $(SCENARIO) --policy $(POLICY) --seed $(SEED) --sigma $(SIGMA) --gps-noise $(GPS_NOISE) \
		--appearance $(APPEARANCE) --unet $(UNET) --out $(OUT) $(call flag,--thesis-mode,THESIS_MODE) \
		$(call opt,--switches,SWITCHES) $(call flag,--record-images,RECORD_IMAGES) \
		$(call flag,--lockstep-pipeline,PIPELINE) $(call opt,--min-free-mb,MIN_FREE_MB) $(call opt,--unet-runtime,UNET_RUNTIME)

benchmark-missions: setup ## N evaluation seeds per case (SIGMAS= POLICIES= GPS_NOISES= SCENARIOS= APPEARANCES= UNET= BENCH_OUT= WORKERS= RAY_ADDRESS= PIPELINE=1)
	@$(AGRI) bench missions --n $(N) --unet $(UNET) $(call opt,--sigmas,SIGMAS) $(call opt,--policies,POLICIES) \
		$(call opt,--gps-noises,GPS_NOISES) $(call opt,--scenarios,SCENARIOS) $(call opt,--appearances,APPEARANCES) \
		$(call opt,--out,BENCH_OUT) $(call opt,--workers,WORKERS) $(call opt,--ray-address,RAY_ADDRESS) \
		$(call flag,--lockstep-pipeline,PIPELINE)

dataset: setup ## generate the sim-labelled segmentation data set (disjoint scene seeds; every look but the left-out one)
	@$(AGRI) seg dataset --out $(SEG_DATA) --seed 0 --appearances training --force

train-segmentation: setup ## train a shipped U-Net, UNET=small|thesis64 (table 3.1 + appearance randomisation); weights + manifest
	@[ -d $(SEG_DATA)/train ] || { $(AGRI) seg dataset --out $(SEG_DATA) --seed 0 --appearances training; }
	@$(AGRI) seg train --data $(SEG_DATA) --unet $(UNET)

train-segmentation-thesis: setup ## the thesis's settings (table 3.1, one look, no randomisation) -> runs/segmentation_thesis/
	@[ -d runs/segmentation_thesis/dataset/train ] || \
		{ $(AGRI) seg dataset --out runs/segmentation_thesis/dataset --seed 0 --appearances default; }
	@$(AGRI) seg train --data runs/segmentation_thesis/dataset --base-channels 4 --threads 1 \
		--out runs/segmentation_thesis/unet_weights.pt

eval-segmentation: setup ## IoU, dice, pixel accuracy, object recall, ms/frame on held-out scenes (UNET= BESIDE=) -> runs/segmentation_eval*.json
	@$(AGRI) seg eval --model $(UNET) $(if $(BESIDE),--beside $(BESIDE))

train-rl: setup ## train an RL target-order agent (AGENT=dqn_thesis|rl; ENV=ros: in the simulator, WORKERS= of them, UNET=, PIPELINE=1; RESUME=1 continues a stopped run)
	@$(AGRI) rl train --env $(ENV) --agent $(AGENT) $(call opt,--episodes,EPISODES) $(call flag,--resume,RESUME) \
		$(if $(filter ros,$(ENV)),--unet $(UNET) $(call opt,--workers,WORKERS) $(call flag,--lockstep-pipeline,PIPELINE))

eval-rl: setup ## nearest/optimal/rl/dqn_thesis, same episodes (ENV=fast|ros EPISODES=N POLICIES=a,b incl. dqn_thesis_ros; ros: WORKERS= RAY_ADDRESS= UNET= PIPELINE=1)
	@$(AGRI) rl eval --env $(ENV) $(call opt,--episodes,EPISODES) $(call opt,--policies,POLICIES) \
		$(if $(filter ros,$(ENV)),--unet $(UNET) $(call opt,--workers,WORKERS) $(call opt,--ray-address,RAY_ADDRESS) \
		$(call flag,--lockstep-pipeline,PIPELINE))

render-compare: setup ## the compiled renderer against TinyRenderer: 3,200 frames (4 seeds x 2 scenarios x 5 looks x 2 cameras x 40 poses), max/mean differences; exit 1 if one differs
	@$(AGRI) bench render-compare --compare --poses 30 --random 10 --seeds 0,1,2,3 --scenarios scattered,vineyard_row \
		--appearances default,low_sun,overcast,dry_season,camera --cameras frontal,downward --move-targets

bench-peer: setup ## the bridge's real-time factor beside PyFlyt 0.29's (quadx, one camera; its own venv runs/peer-venv) -> runs/bench_peer.json
	@$(AGRI) bench peer

bench-rl: setup ## fast-env episodes/s and dqn_thesis training time (JSON)
	@$(AGRI) bench rl

fit-travel-model: setup ## fit config/travel_model.json to the legs of a benchmark run (BENCH=runs/benchmark_missions) or LEGS=a.jsonl
	@legs="$(LEGS)"; if [ -n "$(BENCH)" ]; then legs="$$(ls $(BENCH)/*/legs.jsonl 2>/dev/null)"; fi; \
	if [ -z "$$legs" ]; then echo "fit-travel-model: no legs: BENCH=<a benchmark-missions folder> or LEGS=<file.jsonl>" >&2; exit 2; fi; \
	$(AGRI) rl travel-model fit --legs $$legs

plots: setup ## thesis chapter-6 figures from a recorded mission (BAG=OUT/mission.bag) into its plots/ folder; WINDOW=T0,T1 adds 6.28
	@$(AGRI) plots $(BAG) $(if $(WINDOW),--window $(WINDOW))

rviz: setup ## open rviz with the mission view on your display (MASTER=uri of a running mission, see OUT/ros_master_uri; NS= its namespace)
	@$(AGRI) rviz open $(if $(MASTER),--master $(MASTER)) $(if $(NS),--ns $(NS))

rviz-replay: setup ## replay a mission's bag in rviz on your display (BAG=OUT/mission.bag; docs/rviz.md)
	@$(AGRI) rviz replay --bag $(BAG)

ablation: setup ## thesis mode, the default, and the default minus one switch each, same seeds (N= SIGMAS= SCENARIOS= WORKERS=)
	@$(AGRI) ablation $(if $(filter command line,$(origin N)),--n $(N)) $(call opt,--sigmas,SIGMAS) \
		$(call opt,--scenarios,SCENARIOS) $(call opt,--workers,WORKERS) $(call opt,--ray-address,RAY_ADDRESS) \
		$(call opt,--out,BENCH_OUT)

benchmark: setup ## every speed/quality figure measured in one run -> runs/benchmark.json and a table
	@$(AGRI) bench all

install-check: setup ## build an install space in a temp folder, source only it, run one rostest and a mission from it (PKG= TEST=)
	@bash tools/install_check.sh $(if $(TEST),$(or $(PKG),uav_sim_bridge) $(TEST))

docker-test: ## build the Docker image (docker/Dockerfile) and run make test in it; skipped, with a message, without a Docker engine
	@bash docker/test.sh

goldens: setup ## fly the golden missions and record them anew (only when behaviour is meant to change; CASES= some)
	@$(AGRI) goldens record $(CASES)

clean: ## remove build outputs and run folders (keeps the venv)
	rm -rf catkin_ws/build catkin_ws/devel catkin_ws/logs catkin_ws/.catkin_tools runs
