"""The Cortex-M7 image (build/m7, firmware/target) under QEMU: processor-in-the-loop replay of a
recorded run (replay.py), the image as the flight computer of a lockstep SIL run
(flight_computer.py), and the worst-case stack of its functions (stack_usage.py)."""
