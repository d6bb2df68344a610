"""rfgrasp-bt: RF-visual mechanical search as behaviour trees."""
