"""sim: MuJoCo simulation of climbcap robot designs."""
