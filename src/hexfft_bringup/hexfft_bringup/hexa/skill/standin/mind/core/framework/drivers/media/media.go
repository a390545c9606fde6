// Package media is a stand-in of MIND's mind/core/framework/drivers/media for host builds and
// tests: snapshots are a synthetic 1280x720 picture (a bar that moves with time, so frames
// differ), written as baseline 4:2:0 JPEG; every call is recorded.
package media

import (
	"bytes"
	"errors"
	"image"
	"image/jpeg"
	"os"
	"path/filepath"
	"sync"
	"time"
)

const (
	FrameWidth  = 1280
	FrameHeight = 720
)

var (
	mu        sync.Mutex
	started   bool
	snapshots int
)

// Available returns whether the driver is available.
func Available() bool { return true }

// Start starts the media driver.
func Start() error {
	mu.Lock()
	defer mu.Unlock()
	started = true
	return nil
}

// Close closes the media driver.
func Close() error {
	mu.Lock()
	defer mu.Unlock()
	started = false
	return nil
}

// SnapshotYCbCr returns a 4:2:0 picture of FrameWidth x FrameHeight.
func SnapshotYCbCr() *image.YCbCr {
	img := image.NewYCbCr(image.Rect(0, 0, FrameWidth, FrameHeight), image.YCbCrSubsampleRatio420)
	bar := int(time.Now().UnixNano()/int64(10*time.Millisecond)) % FrameWidth
	for y := 0; y < FrameHeight; y++ {
		row := img.Y[y*img.YStride : (y+1)*img.YStride]
		for x := range row[:FrameWidth] {
			v := uint8((x + y) / 8)
			if x >= bar && x < bar+40 {
				v = 235
			}
			row[x] = v
		}
	}
	for i := range img.Cb {
		img.Cb[i], img.Cr[i] = 128, 128
	}
	mu.Lock()
	snapshots++
	mu.Unlock()
	return img
}

// SnapshotJPEG writes a snapshot to location (an absolute path) as JPEG of quality 1..100.
func SnapshotJPEG(location string, quality int) error {
	mu.Lock()
	ok := started
	mu.Unlock()
	if !ok {
		return errors.New("media is not started")
	}
	if !filepath.IsAbs(location) {
		return errors.New("location must be an absolute path")
	}
	if quality < 1 || quality > 100 {
		return errors.New("quality must be 1..100")
	}
	var buf bytes.Buffer
	if err := jpeg.Encode(&buf, SnapshotYCbCr(), &jpeg.Options{Quality: quality}); err != nil {
		return err
	}
	return os.WriteFile(location, buf.Bytes(), 0o600)
}

// Snapshots counts the snapshots taken (stand-in only).
func Snapshots() int {
	mu.Lock()
	defer mu.Unlock()
	return snapshots
}
