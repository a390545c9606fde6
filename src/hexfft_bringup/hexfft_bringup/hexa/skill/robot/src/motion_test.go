package hexfftskill

import (
	"sync"
	"testing"
	"time"

	"mind/core/framework/drivers/hexabody"
)

// slowBody is a body whose MoveLegs takes 30 ms whatever the duration and records what it got.
func slowBody(t *testing.T) (*body, func() [][6][3]float64, chan struct{}) {
	t.Helper()
	hexabody.Reset()
	if err := hexabody.Start(); err != nil {
		t.Fatal(err)
	}
	var mu sync.Mutex
	var got [][6][3]float64
	b := newBody()
	b.moveLegs = func(lps hexabody.LegPositions, _ int) error {
		var deg [6][3]float64
		for leg, lp := range lps {
			for j, jd := range lp.JointDegrees {
				deg[leg][j] = jd.Degree
			}
		}
		mu.Lock()
		got = append(got, deg)
		mu.Unlock()
		time.Sleep(30 * time.Millisecond)
		return nil
	}
	done := make(chan struct{})
	go b.run(done)
	t.Cleanup(func() { close(done) })
	return b, func() [][6][3]float64 {
		mu.Lock()
		defer mu.Unlock()
		return append([][6][3]float64(nil), got...)
	}, done
}

func uniform(v float64) [6][3]float64 {
	var deg [6][3]float64
	for leg := range deg {
		deg[leg] = [3]float64{90, 100, v}
	}
	return deg
}

func TestTheNewestFrameWinsWhileTheServosAreBusy(t *testing.T) {
	b, got, _ := slowBody(t)
	for k := 0; k < 10; k++ {
		b.command(uniform(100+float64(k)), 10)
		time.Sleep(2 * time.Millisecond)
	}
	time.Sleep(120 * time.Millisecond)
	calls := got()
	if len(calls) >= 10 || len(calls) == 0 {
		t.Fatalf("%d MoveLegs calls for 10 frames 2 ms apart on 30 ms moves", len(calls))
	}
	if last := calls[len(calls)-1][4][2]; last != 109 {
		t.Fatalf("the last move went to %v, not to the newest frame (109)", last)
	}
}

func TestAHoldDropsThePendingFrame(t *testing.T) {
	b, got, _ := slowBody(t)
	b.command(uniform(100), 1000) // taken at once: joint 2 goes down from 120, slowly
	time.Sleep(5 * time.Millisecond)
	b.command(uniform(140), 1000) // waits in the slot while the first move runs (30 ms)
	time.Sleep(15 * time.Millisecond)
	stops := hexabody.CallCounts()["StopLegs"]
	p := b.hold("stop")
	time.Sleep(60 * time.Millisecond)
	for _, c := range got() {
		if c[0][2] == 140 {
			t.Fatal("a frame that was pending when the hold came was still moved to")
		}
	}
	if hexabody.CallCounts()["StopLegs"] != stops+1 {
		t.Fatal("hold must call StopLegs")
	}
	// Held on the way of the move in progress, never towards the dropped frame.
	if !(p[0][2] < 120 && p[0][2] > 100) || b.position() != p {
		t.Fatalf("held at %v, now %v", p[0], b.position()[0])
	}
}
