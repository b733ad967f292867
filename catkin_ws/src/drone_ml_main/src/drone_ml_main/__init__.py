"""drone_ml_main: the thesis's perception, memory, guidance and RL nodes (README)."""
# The generated messages (drone_ml_main.msg) live in the catkin devel / install space, whose package __init__ puts
# this source folder first on sys.path. A process that inherits that sys.path (a multiprocessing or Ray worker)
# then imports this file directly: extending the package path finds drone_ml_main.msg there as well.
from pkgutil import extend_path


__path__ = extend_path(__path__, __name__)
del extend_path
