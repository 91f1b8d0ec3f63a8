test: push
name: café
