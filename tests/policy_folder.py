"""What a policy folder holds, for the tests of training and of the shipped policies."""

#: The files ``tandemlift.train.ppo`` leaves in its output folder.
TRAINED_FILES = [
    "model.zip",
    "vecnormalize.pkl",
    "policy.pth",
    "normalization.json",
    "training.json",
    "curve.png",
]
