# OpenCL C sources shipped as package data (see baker/device.py).
