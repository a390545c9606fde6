package hexfftskill

// The body: every joint frame goes to a motion goroutine through a one-slot channel (newest
// frame wins), which calls hexabody.MoveLegs; a hold stops the legs at once and drops what
// is pending. The SDK documents no joint read-back, so the skill's idea of where the joints
// are is what it commanded, interpolated over each move (reported as "commanded").

import (
	"sync"
	"time"

	"mind/core/framework/drivers/hexabody"
	"mind/core/framework/log"
)

// startDegrees is the posture the skill commands when it starts (joints 0, 1, 2 of every leg):
// from then on it knows where the joints are.
var startDegrees = [3]float64{90, 110, 120}

// startMoveMs is the duration of that move (slow: the robot may stand anywhere before).
var startMoveMs = 1500

type frame struct {
	deg        [6][3]float64
	durationMs int
	gen        int
}

type body struct {
	mu       sync.Mutex
	from, to [6][3]float64
	t0, t1   time.Time
	held     bool
	reason   string
	gen      int
	slot     chan frame
	onFault  func(reason string)
	moveLegs func(hexabody.LegPositions, int) error
}

func newBody() *body {
	b := &body{slot: make(chan frame, 1), held: true, reason: "startup",
		moveLegs: hexabody.MoveLegs}
	for leg := 0; leg < 6; leg++ {
		b.from[leg], b.to[leg] = startDegrees, startDegrees
	}
	return b
}

// stand commands the start posture (blocking for the move).
func (b *body) stand() error {
	now := time.Now()
	b.mu.Lock()
	b.t0, b.t1 = now, now.Add(time.Duration(startMoveMs)*time.Millisecond)
	b.mu.Unlock()
	return b.moveLegs(legPositions(b.to), startMoveMs)
}

func legPositions(deg [6][3]float64) hexabody.LegPositions {
	positions := hexabody.NewLegPositions()
	for leg := 0; leg < 6; leg++ {
		degrees := hexabody.NewJointDegrees()
		degrees.SetDegrees(deg[leg][0], deg[leg][1], deg[leg][2])
		_ = positions.SetLegPosition(leg, hexabody.NewLegPosition().SetJointDegrees(degrees))
	}
	return positions
}

func (b *body) positionLocked(now time.Time) [6][3]float64 {
	if !now.Before(b.t1) || !b.t1.After(b.t0) {
		return b.to
	}
	f := float64(now.Sub(b.t0)) / float64(b.t1.Sub(b.t0))
	var out [6][3]float64
	for leg := range out {
		for j := range out[leg] {
			out[leg][j] = b.from[leg][j] + f*(b.to[leg][j]-b.from[leg][j])
		}
	}
	return out
}

// setFault names who is told when a driver call fails (the current session).
func (b *body) setFault(f func(reason string)) {
	b.mu.Lock()
	b.onFault = f
	b.mu.Unlock()
}

// position is where the commanded motion has the joints now.
func (b *body) position() [6][3]float64 {
	b.mu.Lock()
	defer b.mu.Unlock()
	return b.positionLocked(time.Now())
}

// command hands a frame to the motion goroutine (newest wins) and leaves any hold.
func (b *body) command(deg [6][3]float64, durationMs int) {
	b.mu.Lock()
	b.held, b.reason = false, ""
	f := frame{deg: deg, durationMs: durationMs, gen: b.gen}
	b.mu.Unlock()
	for {
		select {
		case b.slot <- f:
			return
		default:
			select {
			case <-b.slot: // an older frame nobody started yet: the newer one replaces it
			default:
			}
		}
	}
}

// hold stops every leg where it is (hexabody.StopLegs) and drops the pending frame.
func (b *body) hold(reason string) [6][3]float64 {
	now := time.Now()
	b.mu.Lock()
	b.gen++
	select {
	case <-b.slot:
	default:
	}
	p := b.positionLocked(now)
	b.from, b.to, b.t0, b.t1 = p, p, now, now
	b.held, b.reason = true, reason
	b.mu.Unlock()
	if err := hexabody.StopLegs(); err != nil {
		log.Error.Println("hexabody.StopLegs:", err)
	}
	return p
}

// run is the motion goroutine: one MoveLegs per frame, never for a frame a hold dropped.
func (b *body) run(done <-chan struct{}) {
	for {
		select {
		case <-done:
			return
		case f := <-b.slot:
			// The commanded motion starts when the driver gets the frame, not when it came:
			// a frame a hold dropped never moved anything.
			now := time.Now()
			b.mu.Lock()
			current := f.gen == b.gen
			if current {
				b.from = b.positionLocked(now)
				b.to = f.deg
				b.t0, b.t1 = now, now.Add(time.Duration(f.durationMs)*time.Millisecond)
			}
			b.mu.Unlock()
			if !current {
				continue
			}
			if err := b.moveLegs(legPositions(f.deg), f.durationMs); err != nil {
				log.Error.Println("hexabody.MoveLegs:", err)
				b.hold("driver")
				b.mu.Lock()
				onFault := b.onFault
				b.mu.Unlock()
				if onFault != nil {
					onFault("driver")
				}
			}
		}
	}
}
