a: &Ž [1, .xb]
: ¦x [1, .-body x
