// Package hexabody is a stand-in of MIND's mind/core/framework/drivers/hexabody for host builds
// and tests. The signatures are those of the MIND API reference; behind them a simulated body:
// every joint moves linearly to its target over the given duration (as the servos interpolate
// a move), StopLegs freezes every joint where it is, and every call is recorded.
package hexabody

import (
	"errors"
	"sync"
	"time"
)

var (
	OverflowSoftLimit     = errors.New("Calculate overflow soft limit")
	OverflowHardLimit     = errors.New("Calculate overflow hard limit")
	YIsZeroOrNegative     = errors.New("Y is zero or negative")
	JointNumberNotSupport = errors.New("The joint number is not support")
)

var ErrJointNumberOverstep = errors.New("Joint number should be 0~2.")

var ErrLegNumberOverstep = errors.New("The legNumber should be in 0~5.")

// JointDegreeRange is the range of one joint (degrees).
type JointDegreeRange struct {
	Min float64
	Max float64
}

// JointDegreeRanges of joints 0, 1, 2 of every leg.
var JointDegreeRanges = []JointDegreeRange{{35, 145}, {10, 170}, {10, 160}}

// JointDegree is a joint's degree and range.
type JointDegree struct {
	Degree float64
	Range  *JointDegreeRange
}

// JointDegrees of one leg (joints 0..2).
type JointDegrees []JointDegree

// NewJointDegrees gives the three joints of a leg at the middle of their ranges.
func NewJointDegrees() JointDegrees {
	jd := make(JointDegrees, 3)
	for j := range jd {
		r := JointDegreeRanges[j]
		jd[j] = JointDegree{Degree: (r.Min + r.Max) / 2, Range: &JointDegreeRanges[j]}
	}
	return jd
}

// SetDegree sets one joint's degree.
func (jd JointDegrees) SetDegree(jointNumber int, degree float64) error {
	if jointNumber < 0 || jointNumber >= len(jd) {
		return ErrJointNumberOverstep
	}
	jd[jointNumber].Degree = degree
	return nil
}

// SetDegrees sets the three joints' degrees.
func (jd JointDegrees) SetDegrees(degree0, degree1, degree2 float64) {
	jd[0].Degree, jd[1].Degree, jd[2].Degree = degree0, degree1, degree2
}

// LegPosition holds a leg's coordinates (mm) and joint degrees.
type LegPosition struct {
	X            float64
	Y            float64
	Z            float64
	JointDegrees JointDegrees
}

// NewLegPosition returns an empty leg position.
func NewLegPosition() *LegPosition { return &LegPosition{} }

// SetCoordinates sets the leg's coordinates (mm, leg frame).
func (lp *LegPosition) SetCoordinates(x, y, z float64) *LegPosition {
	lp.X, lp.Y, lp.Z = x, y, z
	return lp
}

// SetJointDegrees sets the leg's joint degrees.
func (lp *LegPosition) SetJointDegrees(jointDegrees JointDegrees) *LegPosition {
	lp.JointDegrees = jointDegrees
	return lp
}

// LegPositions maps leg numbers to positions.
type LegPositions map[int]*LegPosition

// NewLegPositions creates an empty set.
func NewLegPositions() LegPositions { return LegPositions{} }

// SetLegPosition puts a leg's position into the set.
func (lps LegPositions) SetLegPosition(legNumber int, legPosition *LegPosition) error {
	if legNumber < 0 || legNumber > 5 {
		return ErrLegNumberOverstep
	}
	lps[legNumber] = legPosition
	return nil
}

// Call is one recorded driver call.
type Call struct {
	Name     string
	At       time.Time
	Degrees  [6][3]float64
	Duration int
}

type servo struct {
	from, to float64
	t0, t1   time.Time
}

func (s *servo) at(now time.Time) float64 {
	if !now.Before(s.t1) || !s.t1.After(s.t0) {
		return s.to
	}
	f := float64(now.Sub(s.t0)) / float64(s.t1.Sub(s.t0))
	if f < 0 {
		f = 0
	}
	return s.from + f*(s.to-s.from)
}

var (
	mu      sync.Mutex
	started bool
	servos  [6][3]servo
	calls   []Call
	stopGen int
	// StandDegrees is the posture Stand moves to (and where the body starts).
	StandDegrees = [3]float64{90, 110, 120}
)

func init() { reset() }

func reset() {
	now := time.Now()
	for leg := range servos {
		for j := range servos[leg] {
			servos[leg][j] = servo{from: StandDegrees[j], to: StandDegrees[j], t0: now, t1: now}
		}
	}
}

func record(name string, duration int) {
	c := Call{Name: name, At: time.Now(), Duration: duration}
	c.Degrees = positionsLocked(c.At)
	calls = append(calls, c)
}

func positionsLocked(now time.Time) [6][3]float64 {
	var out [6][3]float64
	for leg := range servos {
		for j := range servos[leg] {
			out[leg][j] = servos[leg][j].at(now)
		}
	}
	return out
}

// Available returns whether the driver is available.
func Available() bool { return true }

// Start starts the driver.
func Start() error {
	mu.Lock()
	defer mu.Unlock()
	started = true
	record("Start", 0)
	return nil
}

// Close shuts the driver down.
func Close() error {
	mu.Lock()
	defer mu.Unlock()
	started = false
	record("Close", 0)
	return nil
}

// Stand moves every leg to StandDegrees at once.
func Stand() error {
	mu.Lock()
	defer mu.Unlock()
	now := time.Now()
	for leg := range servos {
		for j := range servos[leg] {
			servos[leg][j] = servo{from: StandDegrees[j], to: StandDegrees[j], t0: now, t1: now}
		}
	}
	record("Stand", 0)
	return nil
}

func move(targets map[[2]int]float64, duration int, name string) (int, time.Time, error) {
	mu.Lock()
	defer mu.Unlock()
	if !started {
		return 0, time.Time{}, errors.New("hexabody is not started")
	}
	if duration < 0 || duration > 9999 {
		return 0, time.Time{}, errors.New("duration must be 0..9999 ms")
	}
	for key, deg := range targets {
		r := JointDegreeRanges[key[1]]
		if deg < r.Min || deg > r.Max {
			return 0, time.Time{}, OverflowHardLimit
		}
	}
	now := time.Now()
	end := now.Add(time.Duration(duration) * time.Millisecond)
	for key, deg := range targets {
		s := &servos[key[0]][key[1]]
		*s = servo{from: s.at(now), to: deg, t0: now, t1: end}
	}
	record(name, duration)
	calls[len(calls)-1].Degrees = targetsLocked()
	return stopGen, end, nil
}

func targetsLocked() [6][3]float64 {
	var out [6][3]float64
	for leg := range servos {
		for j := range servos[leg] {
			out[leg][j] = servos[leg][j].to
		}
	}
	return out
}

// wait blocks until the move ends or StopLegs is called (the SDK's moves block).
func wait(gen int, end time.Time) {
	for {
		mu.Lock()
		stopped := stopGen != gen
		mu.Unlock()
		left := time.Until(end)
		if stopped || left <= 0 {
			return
		}
		if left > 2*time.Millisecond {
			left = 2 * time.Millisecond
		}
		time.Sleep(left)
	}
}

// MoveJoint rotates one joint to degree in duration (ms).
func MoveJoint(legNumber, jointNumber int, degree float64, duration int) error {
	if legNumber < 0 || legNumber > 5 {
		return ErrLegNumberOverstep
	}
	if jointNumber < 0 || jointNumber > 2 {
		return ErrJointNumberOverstep
	}
	gen, end, err := move(map[[2]int]float64{{legNumber, jointNumber}: degree}, duration,
		"MoveJoint")
	if err == nil {
		wait(gen, end)
	}
	return err
}

// MoveLegs moves the legs in legPositions (joint degrees) in duration (ms).
func MoveLegs(legPositions LegPositions, duration int) error {
	targets := map[[2]int]float64{}
	for leg, lp := range legPositions {
		if leg < 0 || leg > 5 {
			return ErrLegNumberOverstep
		}
		if lp == nil || len(lp.JointDegrees) != 3 {
			return JointNumberNotSupport
		}
		for j, jd := range lp.JointDegrees {
			targets[[2]int{leg, j}] = jd.Degree
		}
	}
	gen, end, err := move(targets, duration, "MoveLegs")
	if err == nil {
		wait(gen, end)
	}
	return err
}

// StopLegs stops every leg where it is now.
func StopLegs() error {
	mu.Lock()
	defer mu.Unlock()
	now := time.Now()
	for leg := range servos {
		for j := range servos[leg] {
			p := servos[leg][j].at(now)
			servos[leg][j] = servo{from: p, to: p, t0: now, t1: now}
		}
	}
	stopGen++
	record("StopLegs", 0)
	return nil
}

// RelaxLegs reduces servo power in every leg (recorded; the simulated legs stay).
func RelaxLegs() error {
	mu.Lock()
	defer mu.Unlock()
	record("RelaxLegs", 0)
	return nil
}

// --- stand-in only: what tests read back -------------------------------------------------

// Positions gives the simulated joint degrees now.
func Positions() [6][3]float64 {
	mu.Lock()
	defer mu.Unlock()
	return positionsLocked(time.Now())
}

// Calls gives a copy of every recorded call.
func Calls() []Call {
	mu.Lock()
	defer mu.Unlock()
	return append([]Call(nil), calls...)
}

// CallCounts counts the recorded calls by name.
func CallCounts() map[string]int {
	mu.Lock()
	defer mu.Unlock()
	out := map[string]int{}
	for _, c := range calls {
		out[c.Name]++
	}
	return out
}

// Reset puts the simulated body back to StandDegrees and forgets the calls.
func Reset() {
	mu.Lock()
	defer mu.Unlock()
	reset()
	calls = nil
	started = false
}
