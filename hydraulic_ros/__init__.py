"""hydraulic_ros: sliding-mode control of a hydraulic cylinder (Wondimu 2006) as a ROS 2 package."""
__version__ = "0.1.0"
