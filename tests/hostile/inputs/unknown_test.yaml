test: jump
