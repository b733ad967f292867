#!/usr/bin/env python3
from drone_ml_main.rl_train import start_rl_learning_main
start_rl_learning_main()
