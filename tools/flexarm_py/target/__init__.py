"""The Cortex-M7 image (build/m7, firmware/target) under QEMU: processor-in-the-loop replay of a
recorded run (replay.py; `pil run`'s closed loop is the host firmware's --cycle-image,
fsw/image_cycle.hpp), and the worst-case stack of its functions (stack_usage.py)."""
