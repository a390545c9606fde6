package hexfftskill

// The hexfft-hexa protocol, version 1 revision 1.2 (docs/hexa-protocol.md): decoding and
// validation of the bridge's messages, builders of the skill's.

import (
	"bytes"
	"encoding/binary"
	"encoding/json"
	"fmt"
	"math"
	"strings"
	"unicode/utf8"
)

const (
	protocolName          = "hexfft-hexa"
	protocolVersion       = 1
	maxTextBytes          = 64 * 1024
	maxDurationMs         = 9999
	defaultHoldTimeoutMs  = 250
	maxHoldTimeoutMs      = 1000
	maxReasonLength       = 64
	featureTimeSync       = "time_sync"
	cameraMagic           = "HXC1"
	robotHeartbeatSeconds = 0.1
)

// Error codes of `error` replies.
const (
	errUnauthorized       = "unauthorized"
	errUnsupportedVersion = "unsupported_version"
	errExpectedHello      = "expected_hello"
	errBusy               = "busy"
	errCorrupt            = "corrupt"
	errTooLarge           = "too_large"
	errSchema             = "schema"
	errOutOfRange         = "out_of_range"
	errRateExceeded       = "rate_exceeded"
	errStale              = "stale"
)

var closeCodes = map[string]int{errUnauthorized: 4001, errUnsupportedVersion: 4002,
	errExpectedHello: 4003, errBusy: 4009}

// Joint ranges (hexabody.JointDegreeRanges) of joints 0, 1, 2.
var rangeMin = [3]float64{35, 10, 10}
var rangeMax = [3]float64{145, 170, 160}

// protocolError is a rejected message, with its error code.
type protocolError struct {
	code, message string
}

func (e *protocolError) Error() string { return e.code + ": " + e.message }

func schemaError(format string, args ...interface{}) *protocolError {
	return &protocolError{errSchema, fmt.Sprintf(format, args...)}
}

// message is a decoded JSON object (numbers kept as json.Number: integers stay exact).
type message map[string]interface{}

// decode parses one text message of the bridge.
func decode(data []byte) (message, *protocolError) {
	if len(data) > maxTextBytes {
		return nil, &protocolError{errTooLarge, fmt.Sprintf(
			"text message of %d bytes exceeds %d", len(data), maxTextBytes)}
	}
	if !utf8.Valid(data) {
		return nil, &protocolError{errCorrupt, "not UTF-8"}
	}
	dec := json.NewDecoder(bytes.NewReader(data))
	dec.UseNumber()
	var value interface{}
	if err := dec.Decode(&value); err != nil {
		return nil, &protocolError{errCorrupt, "not a JSON document: " + err.Error()}
	}
	if dec.More() {
		return nil, &protocolError{errCorrupt, "more than one JSON document"}
	}
	msg, ok := value.(map[string]interface{})
	if !ok {
		return nil, &protocolError{errCorrupt, "a message must be a JSON object"}
	}
	return message(msg), nil
}

func (m message) str(key string, maxLen int) (string, *protocolError) {
	raw, ok := m[key]
	if !ok {
		return "", schemaError("lacks the field %q", key)
	}
	s, ok := raw.(string)
	if !ok || len(s) > maxLen {
		return "", schemaError("%s must be a string of at most %d characters", key, maxLen)
	}
	return s, nil
}

// integer reads a JSON integer (no fraction, no exponent) within [low, high].
func integer(raw interface{}, key string, low, high int64) (int64, *protocolError) {
	n, ok := raw.(json.Number)
	if !ok || strings.ContainsAny(string(n), ".eE") {
		return 0, schemaError("%s must be an integer, got %v", key, raw)
	}
	v, err := n.Int64()
	if err != nil || v < low || v > high {
		return 0, schemaError("%s = %v is outside [%d, %d]", key, raw, low, high)
	}
	return v, nil
}

func (m message) integer(key string, low, high int64) (int64, *protocolError) {
	raw, ok := m[key]
	if !ok {
		return 0, schemaError("lacks the field %q", key)
	}
	return integer(raw, key, low, high)
}

func number(raw interface{}, key string, low, high float64) (float64, *protocolError) {
	n, ok := raw.(json.Number)
	if !ok {
		return 0, schemaError("%s must be a number, got %v", key, raw)
	}
	v, err := n.Float64()
	if err != nil || math.IsInf(v, 0) || math.IsNaN(v) || v < low || v > high {
		return 0, schemaError("%s = %v is outside [%g, %g]", key, raw, low, high)
	}
	return v, nil
}

const maxSeq = 1<<53 - 1

// hello is a validated hello with its defaults filled in.
type hello struct {
	version          int64
	token            string
	holdTimeoutMs    int64
	feedbackRateHz   float64
	cameraRateHz     float64
	cameraQuality    int
	commandRateHz    float64
	acceptedFeatures []string
}

func parseHello(m message) (*hello, *protocolError) {
	if t, _ := m["type"].(string); t != "hello" {
		return nil, &protocolError{errExpectedHello, "the first message must be hello"}
	}
	p, err := m.str("protocol", 64)
	if err != nil {
		return nil, err
	}
	if p != protocolName {
		return nil, schemaError("protocol must be %q", protocolName)
	}
	h := &hello{holdTimeoutMs: defaultHoldTimeoutMs, commandRateHz: 100, cameraQuality: 85}
	if h.version, err = m.integer("version", 1, maxSeq); err != nil {
		return nil, err
	}
	if h.token, err = m.str("token", 1024); err != nil {
		return nil, err
	}
	if h.token == "" {
		return nil, schemaError("token must not be empty")
	}
	if raw, ok := m["client"]; ok && raw != nil {
		if _, err = m.str("client", 1024); err != nil {
			return nil, err
		}
	}
	if raw, ok := m["command_rate_hz"]; ok && raw != nil {
		if h.commandRateHz, err = number(raw, "command_rate_hz", 1, 1000); err != nil {
			return nil, err
		}
	}
	if raw, ok := m["hold_timeout_ms"]; ok && raw != nil {
		if h.holdTimeoutMs, err = integer(raw, "hold_timeout_ms", 20, maxDurationMs); err != nil {
			return nil, err
		}
	}
	if raw, ok := m["feedback_rate_hz"]; ok && raw != nil {
		if h.feedbackRateHz, err = number(raw, "feedback_rate_hz", 0, 1000); err != nil {
			return nil, err
		}
	}
	if raw, ok := m["camera"]; ok && raw != nil {
		cam, ok := raw.(map[string]interface{})
		if !ok {
			return nil, schemaError("camera must be an object")
		}
		rate, present := cam["rate_hz"]
		if !present {
			return nil, schemaError("camera lacks the field \"rate_hz\"")
		}
		if h.cameraRateHz, err = number(rate, "camera.rate_hz", 0, 100); err != nil {
			return nil, err
		}
		if q, ok := cam["quality"]; ok && q != nil {
			v, err := integer(q, "camera.quality", 1, 100)
			if err != nil {
				return nil, err
			}
			h.cameraQuality = int(v)
		}
	}
	if raw, ok := m["features"]; ok && raw != nil {
		list, ok := raw.([]interface{})
		if !ok || len(list) > 32 {
			return nil, schemaError("features must be a list of at most 32 strings")
		}
		for _, f := range list {
			s, ok := f.(string)
			if !ok || s == "" || len(s) > 64 {
				return nil, schemaError("features must be short strings")
			}
			h.acceptedFeatures = append(h.acceptedFeatures, s)
		}
	}
	return h, nil
}

// joints is a validated joint frame.
type joints struct {
	deg        [6][3]float64
	durationMs int
}

func parseJointMatrix(raw interface{}) ([6][3]float64, *protocolError) {
	var out [6][3]float64
	legs, ok := raw.([]interface{})
	if !ok || len(legs) != 6 {
		return out, schemaError("deg must be a list of 6 legs")
	}
	for leg, row := range legs {
		js, ok := row.([]interface{})
		if !ok || len(js) != 3 {
			return out, schemaError("deg[%d] must be a list of 3 joint angles", leg)
		}
		for j, x := range js {
			v, err := number(x, fmt.Sprintf("deg[%d][%d]", leg, j), -1e9, 1e9)
			if err != nil {
				return out, err
			}
			out[leg][j] = v
		}
	}
	return out, nil
}

func checkRanges(deg [6][3]float64) *protocolError {
	for leg := range deg {
		for j, x := range deg[leg] {
			if x < rangeMin[j] || x > rangeMax[j] {
				return &protocolError{errOutOfRange, fmt.Sprintf(
					"joints.deg[%d][%d] = %.3f deg is outside [%g, %g]", leg, j, x,
					rangeMin[j], rangeMax[j])}
			}
		}
	}
	return nil
}

func parseJoints(m message) (*joints, *protocolError) {
	d, err := m.integer("duration_ms", 0, maxDurationMs)
	if err != nil {
		return nil, err
	}
	raw, ok := m["deg"]
	if !ok {
		return nil, schemaError("joints lacks the field \"deg\"")
	}
	deg, err := parseJointMatrix(raw)
	if err != nil {
		return nil, err
	}
	return &joints{deg: deg, durationMs: int(d)}, nil
}

func parseReason(m message) (string, *protocolError) {
	r, err := m.str("reason", maxReasonLength)
	if err != nil {
		return "", err
	}
	if r == "" {
		return "", schemaError("reason must not be empty")
	}
	return r, nil
}

// --------------------------------------------------------------------------- builders

func round3(deg [6][3]float64) [][]float64 {
	out := make([][]float64, 6)
	for leg := range deg {
		out[leg] = make([]float64, 3)
		for j := range deg[leg] {
			out[leg][j] = math.Round(deg[leg][j]*1000) / 1000
		}
	}
	return out
}

func encode(v interface{}) []byte {
	data, err := json.Marshal(v)
	if err != nil {
		panic(err) // only our own builders come here
	}
	return data
}

func errorMessage(code, text string, seq *int64, fatal bool) []byte {
	return encode(map[string]interface{}{"type": "error", "code": code, "message": text,
		"seq": seq, "fatal": fatal})
}

func heldMessage(reason string, deg [6][3]float64, seq *int64) []byte {
	return encode(map[string]interface{}{"type": "held", "reason": reason, "deg": round3(deg),
		"seq": seq})
}

func cameraFrame(seq uint32, t float64, jpeg []byte) []byte {
	out := make([]byte, 16+len(jpeg))
	copy(out, cameraMagic)
	binary.BigEndian.PutUint32(out[4:], seq)
	binary.BigEndian.PutUint64(out[8:], math.Float64bits(t))
	copy(out[16:], jpeg)
	return out
}
