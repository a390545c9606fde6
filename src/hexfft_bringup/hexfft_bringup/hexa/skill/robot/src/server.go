package hexfftskill

// The WebSocket server of the skill: handshake, one controlling session, the read loop, one
// writer goroutine per connection, the watchdog, feedback, heartbeats and camera frames.

import (
	"crypto/rand"
	"crypto/subtle"
	"encoding/hex"
	"errors"
	"net"
	"net/http"
	"os"
	"path/filepath"
	"sync"
	"time"

	"github.com/gorilla/websocket"

	"mind/core/framework/drivers/media"
	"mind/core/framework/log"
)

// Config of the skill's server.
type Config struct {
	Listen          string  // host:port; ":7590" on the robot, "127.0.0.1:0" in tests
	Path            string  // WebSocket path
	Token           string  // the shared secret
	MaxRateHz       float64 // joint frames per second (token bucket)
	RateBurst       int     // frames that may come at once
	MaxCameraRateHz float64
	MaxFeedbackHz   float64
	Camera          bool
	SnapshotDir     string // where SnapshotJPEG writes its file
}

// DefaultConfig is the robot's configuration but for the token.
func DefaultConfig() Config {
	return Config{Listen: ":7590", Path: "/hexfft", MaxRateHz: 200, RateBurst: 50,
		MaxCameraRateHz: 15, MaxFeedbackHz: 100, Camera: true, SnapshotDir: os.TempDir()}
}

// Server serves the protocol.
type Server struct {
	cfg      Config
	start    time.Time
	body     *body
	mu       sync.Mutex
	current  *session
	listener net.Listener
	http     *http.Server
	done     chan struct{}
	upgrader websocket.Upgrader
}

// NewServer builds a server; Start makes it listen.
func NewServer(cfg Config) *Server {
	return &Server{cfg: cfg, start: time.Now(), body: newBody(), done: make(chan struct{}),
		upgrader: websocket.Upgrader{HandshakeTimeout: 2 * time.Second,
			ReadBufferSize: 4096, WriteBufferSize: 4096}}
}

// clock is the skill's monotonic clock (s): every robot time on the wire comes from it.
func (s *Server) clock() float64 { return time.Since(s.start).Seconds() }

// Start commands the start posture, then listens; returns the bound address.
func (s *Server) Start() (string, error) {
	if s.cfg.Token == "" {
		return "", errors.New("no token: the skill refuses to serve without a shared secret")
	}
	if err := s.body.stand(); err != nil {
		return "", err
	}
	ln, err := net.Listen("tcp", s.cfg.Listen)
	if err != nil {
		return "", err
	}
	s.listener = ln
	mux := http.NewServeMux()
	mux.HandleFunc(s.cfg.Path, s.handle)
	s.http = &http.Server{Handler: mux, ReadHeaderTimeout: 2 * time.Second}
	go s.body.run(s.done)
	go func() { _ = s.http.Serve(ln) }()
	return ln.Addr().String(), nil
}

// Stop holds the robot and closes every connection.
func (s *Server) Stop() {
	s.mu.Lock()
	current := s.current
	s.current = nil
	s.mu.Unlock()
	if current != nil {
		current.conn.Close()
	}
	s.body.hold("shutdown")
	if s.http != nil {
		_ = s.http.Close()
	}
	close(s.done)
}

func (s *Server) refuse(conn *websocket.Conn, code, text string) {
	deadline := time.Now().Add(time.Second)
	_ = conn.SetWriteDeadline(deadline)
	_ = conn.WriteMessage(websocket.TextMessage, errorMessage(code, text, nil, true))
	_ = conn.WriteControl(websocket.CloseMessage,
		websocket.FormatCloseMessage(closeCodes[code], code), deadline)
	conn.Close()
}

func (s *Server) handle(w http.ResponseWriter, r *http.Request) {
	conn, err := s.upgrader.Upgrade(w, r, nil)
	if err != nil {
		return
	}
	// Larger texts than the protocol's 64 KiB are answered too_large; far larger ones close.
	conn.SetReadLimit(8 * maxTextBytes)
	_ = conn.SetReadDeadline(time.Now().Add(2 * time.Second))
	kind, data, err := conn.ReadMessage()
	if err != nil {
		var netErr net.Error
		if errors.As(err, &netErr) && netErr.Timeout() {
			s.refuse(conn, errExpectedHello, "no hello within 2 s")
		} else {
			conn.Close()
		}
		return
	}
	if kind != websocket.TextMessage {
		s.refuse(conn, errExpectedHello, "the first message must be a hello (text)")
		return
	}
	msg, perr := decode(data)
	var h *hello
	if perr == nil {
		h, perr = parseHello(msg)
	}
	if perr != nil {
		s.refuse(conn, errExpectedHello, perr.message)
		return
	}
	if h.version != protocolVersion {
		s.refuse(conn, errUnsupportedVersion, "this skill speaks version 1")
		return
	}
	if subtle.ConstantTimeCompare([]byte(h.token), []byte(s.cfg.Token)) != 1 {
		s.refuse(conn, errUnauthorized, "wrong token")
		return
	}
	s.mu.Lock()
	previous := s.current
	if previous != nil && previous.alive() {
		s.mu.Unlock()
		s.refuse(conn, errBusy, "another bridge controls this robot")
		return
	}
	sess := newSession(s, conn, h)
	s.current = sess
	s.mu.Unlock()
	if previous != nil {
		// Silent beyond its hold timeout: half-open; its watchdog has held the robot.
		log.Warn.Println("replacing a silent session", previous.id)
		previous.conn.Close()
	}
	_ = conn.SetReadDeadline(time.Time{})
	sess.run()
}

func sessionID() string {
	b := make([]byte, 6)
	_, _ = rand.Read(b)
	return hex.EncodeToString(b)
}

type outgoing struct {
	kind  int
	data  []byte
	build func() []byte // built right before the write (time_sync_reply's t2)
}

type session struct {
	srv         *Server
	conn        *websocket.Conn
	id          string
	hello       *hello
	holdTimeout time.Duration
	cameraRate  float64
	out         chan outgoing
	done        chan struct{}

	mu            sync.Mutex
	lastSeq       int64
	lastHeard     time.Time
	lastSent      time.Time
	watchdogFired bool
	outSeq        int64
	tokens        float64
	tokensAt      time.Time
}

func newSession(srv *Server, conn *websocket.Conn, h *hello) *session {
	hold := h.holdTimeoutMs
	if hold > maxHoldTimeoutMs {
		hold = maxHoldTimeoutMs
	}
	rate := h.cameraRateHz
	if rate > srv.cfg.MaxCameraRateHz {
		rate = srv.cfg.MaxCameraRateHz
	}
	if !srv.cfg.Camera || !media.Available() {
		rate = 0
	}
	now := time.Now()
	return &session{srv: srv, conn: conn, id: sessionID(), hello: h,
		holdTimeout: time.Duration(hold) * time.Millisecond, cameraRate: rate,
		out: make(chan outgoing, 256), done: make(chan struct{}), lastSeq: -1,
		lastHeard: now, lastSent: now, tokens: float64(srv.cfg.RateBurst), tokensAt: now}
}

func (s *session) alive() bool {
	s.mu.Lock()
	defer s.mu.Unlock()
	return time.Since(s.lastHeard) <= s.holdTimeout
}

func (s *session) send(item outgoing) {
	select {
	case s.out <- item:
	case <-s.done:
	default:
		log.Warn.Println("outgoing queue full: a message was dropped")
	}
}

func (s *session) sendText(data []byte) { s.send(outgoing{kind: websocket.TextMessage, data: data}) }

func (s *session) lastSeqPtr() *int64 {
	if s.lastSeq < 0 {
		return nil
	}
	v := s.lastSeq
	return &v
}

func (s *session) nextOutSeq() int64 {
	s.mu.Lock()
	defer s.mu.Unlock()
	s.outSeq++
	return s.outSeq
}

func (s *session) writer() {
	for {
		select {
		case <-s.done:
			return
		case item := <-s.out:
			data := item.data
			if item.build != nil {
				data = item.build()
			}
			_ = s.conn.SetWriteDeadline(time.Now().Add(time.Second))
			if err := s.conn.WriteMessage(item.kind, data); err != nil {
				s.conn.Close()
				return
			}
			s.mu.Lock()
			s.lastSent = time.Now()
			s.mu.Unlock()
		}
	}
}

func (s *session) run() {
	b := s.srv.body
	cam := map[string]interface{}{"width": media.FrameWidth, "height": media.FrameHeight,
		"rate_hz": s.cameraRate}
	if s.cameraRate == 0 {
		cam["width"], cam["height"] = 0, 0
	}
	s.sendText(encode(map[string]interface{}{"type": "welcome", "version": protocolVersion,
		"robot": "hexa", "session": s.id, "hold_timeout_ms": s.holdTimeout.Milliseconds(),
		"max_rate_hz": s.srv.cfg.MaxRateHz,
		"ranges_deg":  map[string]interface{}{"min": rangeMin[:], "max": rangeMax[:]},
		"deg":         round3(b.position()), "camera": cam,
		"features": []string{featureTimeSync}}))
	go s.writer()
	go s.ticker()
	if s.cameraRate > 0 {
		go s.camera()
	}
	b.setFault(func(reason string) {
		s.mu.Lock()
		seq := s.lastSeqPtr()
		s.mu.Unlock()
		s.sendText(heldMessage(reason, b.position(), seq))
	})
	for {
		kind, data, err := s.conn.ReadMessage()
		if err != nil {
			break
		}
		s.onMessage(kind, data)
	}
	close(s.done)
	s.conn.Close()
	s.srv.mu.Lock()
	mine := s.srv.current == s
	if mine {
		s.srv.current = nil
	}
	s.srv.mu.Unlock()
	if mine {
		b.hold("link_lost")
	}
}

// violation answers a rejected message and holds (but for rate_exceeded).
func (s *session) violation(perr *protocolError, seq *int64) {
	s.sendText(errorMessage(perr.code, perr.message, seq, false))
	if perr.code == errRateExceeded {
		return
	}
	deg := s.srv.body.hold("error")
	s.mu.Lock()
	last := s.lastSeqPtr()
	s.mu.Unlock()
	s.sendText(heldMessage("error", deg, last))
}

func (s *session) onMessage(kind int, data []byte) {
	t1 := s.srv.clock()
	now := time.Now()
	s.mu.Lock()
	s.lastHeard, s.watchdogFired = now, false
	s.mu.Unlock()
	if kind != websocket.TextMessage {
		s.violation(schemaError("the bridge sends no binary messages"), nil)
		return
	}
	msg, perr := decode(data)
	if perr != nil {
		s.violation(perr, nil)
		return
	}
	kindName, _ := msg["type"].(string)
	switch kindName {
	case "joints", "hold", "heartbeat", "time_sync":
	case "hello":
		s.violation(schemaError("hello after the handshake"), nil)
		return
	default:
		s.violation(schemaError("unknown message type %q", kindName), nil)
		return
	}
	seq, perr := msg.integer("seq", 0, maxSeq)
	if perr != nil {
		s.violation(perr, nil)
		return
	}
	s.mu.Lock()
	stale := seq <= s.lastSeq
	last := s.lastSeq
	if !stale {
		s.lastSeq = seq
	}
	s.mu.Unlock()
	if stale {
		s.violation(&protocolError{errStale, "seq " + itoa(seq) + " after " + itoa(last)}, &seq)
		return
	}
	switch kindName {
	case "heartbeat":
	case "time_sync":
		t0, perr := number(msg["t0"], "t0", -1e18, 1e18)
		if perr != nil {
			s.violation(perr, &seq)
			return
		}
		s.send(outgoing{kind: websocket.TextMessage, build: func() []byte {
			return encode(map[string]interface{}{"type": "time_sync_reply", "seq": seq,
				"t0": t0, "t1": t1, "t2": s.srv.clock()})
		}})
	case "hold":
		reason, perr := parseReason(msg)
		if perr != nil {
			s.violation(perr, &seq)
			return
		}
		s.sendText(heldMessage(reason, s.srv.body.hold(reason), &seq))
	case "joints":
		frame, perr := parseJoints(msg)
		if perr == nil {
			perr = checkRanges(frame.deg)
		}
		if perr != nil {
			s.violation(perr, &seq)
			return
		}
		if !s.allow(now) {
			s.violation(&protocolError{errRateExceeded, "more joint frames than max_rate_hz"},
				&seq)
			return
		}
		s.srv.body.command(frame.deg, frame.durationMs)
	}
}

func (s *session) allow(now time.Time) bool {
	s.mu.Lock()
	defer s.mu.Unlock()
	s.tokens += now.Sub(s.tokensAt).Seconds() * s.srv.cfg.MaxRateHz
	if burst := float64(s.srv.cfg.RateBurst); s.tokens > burst {
		s.tokens = burst
	}
	s.tokensAt = now
	if s.tokens < 1 {
		return false
	}
	s.tokens--
	return true
}

// ticker: the watchdog (also while holding), feedback and idle heartbeats.
func (s *session) ticker() {
	tick := time.NewTicker(5 * time.Millisecond)
	defer tick.Stop()
	var feedbackPeriod time.Duration
	rate := s.hello.feedbackRateHz
	if rate > s.srv.cfg.MaxFeedbackHz {
		rate = s.srv.cfg.MaxFeedbackHz
	}
	if rate > 0 {
		feedbackPeriod = time.Duration(float64(time.Second) / rate)
	}
	nextFeedback := time.Now()
	for {
		select {
		case <-s.done:
			return
		case now := <-tick.C:
			s.mu.Lock()
			fire := !s.watchdogFired && now.Sub(s.lastHeard) > s.holdTimeout
			if fire {
				s.watchdogFired = true
			}
			idle := now.Sub(s.lastSent) >= time.Duration(robotHeartbeatSeconds*float64(time.Second))
			s.mu.Unlock()
			if fire {
				deg := s.srv.body.hold("watchdog")
				s.mu.Lock()
				seq := s.lastSeqPtr()
				s.mu.Unlock()
				s.sendText(heldMessage("watchdog", deg, seq))
			}
			if feedbackPeriod > 0 && !now.Before(nextFeedback) {
				nextFeedback = now.Add(feedbackPeriod)
				s.sendText(encode(map[string]interface{}{"type": "joint_state",
					"seq": s.nextOutSeq(), "t": s.srv.clock(), "source": "commanded",
					"deg": round3(s.srv.body.position())}))
			} else if idle {
				s.mu.Lock()
				s.lastSent = now // one heartbeat per idle period, even while it is queued
				s.mu.Unlock()
				s.sendText(encode(map[string]interface{}{"type": "heartbeat",
					"seq": s.nextOutSeq()}))
			}
		}
	}
}

// camera: SnapshotJPEG at the session's rate, each frame stamped with the time read right
// before the snapshot.
func (s *session) camera() {
	path := filepath.Join(s.srv.cfg.SnapshotDir, "hexfft-snapshot-"+s.id+".jpg")
	defer os.Remove(path)
	period := time.Duration(float64(time.Second) / s.cameraRate)
	quality := s.hello.cameraQuality
	var seq uint32
	next := time.Now()
	for {
		select {
		case <-s.done:
			return
		case <-time.After(time.Until(next)):
		}
		next = next.Add(period)
		if late := time.Since(next); late > period {
			next = time.Now().Add(period)
		}
		t := s.srv.clock()
		if err := media.SnapshotJPEG(path, quality); err != nil {
			log.Error.Println("media.SnapshotJPEG:", err)
			continue
		}
		jpeg, err := os.ReadFile(path)
		if err != nil || len(jpeg) < 4 || len(jpeg) > 2*1024*1024 {
			log.Error.Println("snapshot unreadable or over 2 MiB:", err)
			continue
		}
		seq++
		s.send(outgoing{kind: websocket.BinaryMessage, data: cameraFrame(seq, t, jpeg)})
	}
}

func itoa(v int64) string { return string(encode(v)) }
