parameters:
	T: 0.8 s
