# Session 16: the light-tracing partition against path tracing alone, block by block.
# Inputs (made with the caustic-split and light-tracing patches, in the current directory):
#   v0-S.exr  render materials --spp 1024 --seed S                (S = 11..14)
#   v8-S.exr  LIMN_CAUSTIC=8 render materials --spp 1024 --seed S
#   vlt-S.raw LT_DIRECTED=1 lt materials 4000000 100+S vlt-S.raw
# Run with the Mitsuba venv's Python (it reads EXR through mitsuba).
import numpy as np, mitsuba as mi
mi.set_variant("scalar_rgb")
def load(p): return np.array(mi.Bitmap(p).convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32))
ref=load('/work/main/reference_images/materials.exr'); H,W,_=ref.shape
B=16
def blocks(x): return x.mean(axis=2).reshape(H//B,B,W//B,B).mean(axis=(1,3)).ravel()
seeds=[11,12,13,14]
ctrl=np.array([blocks(load(f'v0-{s}.exr')) for s in seeds])
lt=np.array([blocks(load(f'v8-{s}.exr')+np.fromfile(f'vlt-{s}.raw',dtype='<f4').reshape(ref.shape)) for s in seeds])
rb=blocks(ref)
for name,x in [("path tracer alone",ctrl),("path tracer + light tracer",lt)]:
    m=x.mean(axis=0); se=x.std(axis=0,ddof=1)/np.sqrt(len(seeds))
    ok=rb>1e-3
    z=(m-rb)[ok]/se[ok]
    rel=((m-rb)/rb)[ok]
    print(f"{name}: blocks {ok.sum()}, rms z {np.sqrt((z**2).mean()):.2f}, |z|>3: {(abs(z)>3).sum()}, mean rel diff {rel.mean()*100:+.3f}%, rms rel diff {np.sqrt((rel**2).mean())*100:.2f}%, rel s.e. median {np.median(se[ok]/rb[ok])*100:.2f}%")
    print("   image mean diff %+.4f%%" % ((x.mean()-rb.mean())/rb.mean()*100))
mc=ctrl.mean(axis=0); sc=ctrl.std(axis=0,ddof=1)/2
ml=lt.mean(axis=0); sl=lt.std(axis=0,ddof=1)/2
s=np.sqrt(sc**2+sl**2); ok=s>0
z=(ml-mc)[ok]/s[ok]
print(f"light tracer combination against path tracer alone: blocks {ok.sum()}, rms z {np.sqrt((z**2).mean()):.2f}, |z|>3: {(abs(z)>3).sum()}, |z|>2: {(abs(z)>2).sum()}, max |z| {abs(z).max():.2f}, mean z {z.mean():+.2f}")
print("image means: lt %.6f ctrl %.6f, diff %+.4f%%" % (lt.mean(), ctrl.mean(), (lt.mean()-ctrl.mean())/ctrl.mean()*100))
# global: per-seed image means
gl=lt.mean(axis=1); gc=ctrl.mean(axis=1)
print("per-seed image means lt", np.round(gl,6), "ctrl", np.round(gc,6))
