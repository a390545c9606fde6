module skill

go 1.19

require (
	github.com/gorilla/websocket v1.5.0
	mind v0.0.0
)

// Host builds and tests only: the MIND driver packages are the stand-in written from the MIND
// API reference, the WebSocket library is Debian's (golang-github-gorilla-websocket-dev).
replace mind => ./standin/mind

replace github.com/gorilla/websocket => /usr/share/gocode/src/github.com/gorilla/websocket
