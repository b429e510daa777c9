"""The solve: its options, the integration (diffrax), the batch paths, the exact-kinematics
chain, the stored programs, and the states read out as a Response."""
