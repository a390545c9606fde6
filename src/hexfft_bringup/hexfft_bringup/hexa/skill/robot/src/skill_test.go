package hexfftskill

import (
	"encoding/binary"
	"encoding/json"
	"math"
	"strings"
	"testing"
	"time"

	"github.com/gorilla/websocket"

	"mind/core/framework/drivers/hexabody"
	"mind/core/framework/drivers/media"
)

const testToken = "go-test-token"

func startServer(t *testing.T) (*Server, string) {
	t.Helper()
	startMoveMs = 20
	hexabody.Reset()
	if err := hexabody.Start(); err != nil {
		t.Fatal(err)
	}
	if err := media.Start(); err != nil {
		t.Fatal(err)
	}
	cfg := DefaultConfig()
	cfg.Listen, cfg.Token, cfg.SnapshotDir = "127.0.0.1:0", testToken, t.TempDir()
	srv := NewServer(cfg)
	addr, err := srv.Start()
	if err != nil {
		t.Fatal(err)
	}
	t.Cleanup(srv.Stop)
	return srv, "ws://" + addr + "/hexfft"
}

type client struct {
	t    *testing.T
	conn *websocket.Conn
	seq  int
}

func dial(t *testing.T, url string, hello map[string]interface{}) (*client, map[string]interface{}) {
	t.Helper()
	conn, _, err := websocket.DefaultDialer.Dial(url, nil)
	if err != nil {
		t.Fatal(err)
	}
	t.Cleanup(func() { conn.Close() })
	c := &client{t: t, conn: conn}
	msg := map[string]interface{}{"type": "hello", "protocol": "hexfft-hexa", "version": 1,
		"token": testToken, "hold_timeout_ms": 250, "feedback_rate_hz": 0}
	for k, v := range hello {
		msg[k] = v
	}
	c.send(msg)
	return c, c.expect("welcome", nil)
}

func (c *client) send(msg map[string]interface{}) {
	data, _ := json.Marshal(msg)
	if err := c.conn.WriteMessage(websocket.TextMessage, data); err != nil {
		c.t.Fatal(err)
	}
}

func (c *client) next() int { c.seq++; return c.seq }

// expect returns the next text message of the given type within 5 s (a gorilla connection
// does not survive a read timeout, so one deadline covers the whole wait).
func (c *client) expect(kind string, where func(map[string]interface{}) bool) map[string]interface{} {
	c.t.Helper()
	_ = c.conn.SetReadDeadline(time.Now().Add(5 * time.Second))
	for {
		mt, data, err := c.conn.ReadMessage()
		if err != nil {
			c.t.Fatalf("waiting for %s: %v", kind, err)
		}
		if mt != websocket.TextMessage {
			continue
		}
		var msg map[string]interface{}
		if err := json.Unmarshal(data, &msg); err != nil {
			c.t.Fatal(err)
		}
		if msg["type"] == kind && (where == nil || where(msg)) {
			return msg
		}
	}
}

func degrees(v float64) [][]float64 {
	out := make([][]float64, 6)
	for leg := range out {
		out[leg] = []float64{90, 100, v}
	}
	return out
}

func TestJointsDriveMoveLegsAndHoldStopsTheLegs(t *testing.T) {
	_, url := startServer(t)
	c, welcome := dial(t, url, nil)
	deg := welcome["deg"].([]interface{})
	if len(deg) != 6 {
		t.Fatalf("welcome deg: %v", deg)
	}
	before := hexabody.CallCounts()["MoveLegs"]
	c.send(map[string]interface{}{"type": "joints", "seq": c.next(), "duration_ms": 20,
		"deg": degrees(100)})
	time.Sleep(60 * time.Millisecond)
	if got := hexabody.CallCounts()["MoveLegs"]; got != before+1 {
		t.Fatalf("MoveLegs calls %d, want %d", got, before+1)
	}
	p := hexabody.Positions()
	if math.Abs(p[3][2]-100) > 1e-6 || math.Abs(p[3][1]-100) > 1e-6 {
		t.Fatalf("the simulated servos did not follow: %v", p[3])
	}
	calls := hexabody.Calls()
	last := calls[len(calls)-1]
	if last.Name != "MoveLegs" || last.Duration != 20 || last.Degrees[5][2] != 100 {
		t.Fatalf("MoveLegs recorded %+v", last)
	}
	stops := hexabody.CallCounts()["StopLegs"]
	seq := c.next()
	c.send(map[string]interface{}{"type": "hold", "seq": seq, "reason": "operator_stop"})
	held := c.expect("held", nil)
	if held["reason"] != "operator_stop" || held["seq"].(float64) != float64(seq) {
		t.Fatalf("held %v", held)
	}
	if hexabody.CallCounts()["StopLegs"] != stops+1 {
		t.Fatal("hold must call StopLegs")
	}
}

func TestTheWatchdogStopsTheLegsWhenTheBridgeFallsSilent(t *testing.T) {
	_, url := startServer(t)
	c, _ := dial(t, url, map[string]interface{}{"hold_timeout_ms": 50})
	seq := c.next()
	c.send(map[string]interface{}{"type": "joints", "seq": seq, "duration_ms": 10,
		"deg": degrees(110)})
	_ = c.conn.SetReadDeadline(time.Now().Add(5 * time.Second))
	for {
		_, data, err := c.conn.ReadMessage()
		if err != nil {
			t.Fatal(err)
		}
		var msg map[string]interface{}
		_ = json.Unmarshal(data, &msg)
		if msg["type"] == "held" {
			if msg["reason"] != "watchdog" || msg["seq"].(float64) != float64(seq) {
				t.Fatalf("held %v", msg)
			}
			break
		}
	}
	calls := hexabody.Calls()
	if calls[len(calls)-1].Name != "StopLegs" {
		t.Fatalf("the last driver call must be StopLegs, got %s", calls[len(calls)-1].Name)
	}
}

func TestAnOutOfRangeFrameNeverReachesTheDriver(t *testing.T) {
	_, url := startServer(t)
	c, _ := dial(t, url, nil)
	before := hexabody.CallCounts()["MoveLegs"]
	bad := degrees(100)
	bad[2][0] = 150
	c.send(map[string]interface{}{"type": "joints", "seq": c.next(), "duration_ms": 10,
		"deg": bad})
	e := c.expect("error", nil)
	if e["code"] != "out_of_range" || !strings.Contains(e["message"].(string), "[2][0]") {
		t.Fatalf("error %v", e)
	}
	time.Sleep(30 * time.Millisecond)
	if hexabody.CallCounts()["MoveLegs"] != before {
		t.Fatal("an out-of-range frame reached MoveLegs")
	}
}

func TestCameraFramesCarryTheCaptureTime(t *testing.T) {
	srv, url := startServer(t)
	c, welcome := dial(t, url, map[string]interface{}{"camera": map[string]interface{}{
		"rate_hz": 10, "quality": 70}})
	if welcome["camera"].(map[string]interface{})["width"].(float64) != media.FrameWidth {
		t.Fatalf("welcome camera %v", welcome["camera"])
	}
	_ = c.conn.SetReadDeadline(time.Now().Add(5 * time.Second))
	beat := time.Now()
	for {
		if time.Since(beat) > 50*time.Millisecond {
			c.send(map[string]interface{}{"type": "heartbeat", "seq": c.next()})
			beat = time.Now()
		}
		mt, data, err := c.conn.ReadMessage()
		if err != nil {
			t.Fatal(err)
		}
		if mt != websocket.BinaryMessage {
			continue
		}
		received := srv.clock()
		if string(data[:4]) != cameraMagic || binary.BigEndian.Uint32(data[4:8]) != 1 {
			t.Fatalf("header %q", data[:8])
		}
		captured := math.Float64frombits(binary.BigEndian.Uint64(data[8:16]))
		if !(captured > 0 && captured <= received) {
			t.Fatalf("capture time %f, received %f", captured, received)
		}
		if data[16] != 0xff || data[17] != 0xd8 || data[len(data)-2] != 0xff ||
			data[len(data)-1] != 0xd9 {
			t.Fatal("the payload is not one JPEG")
		}
		return
	}
}

func TestTimeSyncIsAnsweredOnTheSkillClock(t *testing.T) {
	_, url := startServer(t)
	c, welcome := dial(t, url, nil)
	if !strings.Contains(string(encode(welcome["features"])), featureTimeSync) {
		t.Fatalf("features %v", welcome["features"])
	}
	seq := c.next()
	c.send(map[string]interface{}{"type": "time_sync", "seq": seq, "t0": 12.5})
	r := c.expect("time_sync_reply", nil)
	if r["t0"].(float64) != 12.5 || r["t2"].(float64) < r["t1"].(float64) ||
		r["seq"].(float64) != float64(seq) {
		t.Fatalf("reply %v", r)
	}
}

func TestHelloValidation(t *testing.T) {
	for _, tc := range []struct {
		text, code string
	}{
		{`{"type":"hello","protocol":"hexfft-hexa","version":1,"token":"t"}`, ""},
		{`{"type":"hello","protocol":"hexfft-hexa","version":1}`, errSchema},
		{`{"type":"hello","protocol":"hexfft-hexa","version":1.0,"token":"t"}`, errSchema},
		{`{"type":"hello","protocol":"hexfft-hexa","version":1,"token":"t","hold_timeout_ms":5}`,
			errSchema},
		{`{"type":"heartbeat","seq":1}`, errExpectedHello},
	} {
		msg, perr := decode([]byte(tc.text))
		if perr == nil {
			_, perr = parseHello(msg)
		}
		got := ""
		if perr != nil {
			got = perr.code
		}
		if got != tc.code {
			t.Errorf("%s: got %q, want %q", tc.text, got, tc.code)
		}
	}
	if _, perr := decode([]byte{0xff, 0xfe}); perr == nil || perr.code != errCorrupt {
		t.Error("invalid UTF-8 must be corrupt")
	}
}
