<?xml version="1.0" encoding="utf-8"?>
<!--
    Mitsuba 3 version of scenes/cornell-box.toml: the same geometry, materials,
    light, camera and render settings, written by hand to mean exactly what
    the TOML means (scene format version 1).

    Conventions carried over:
    - our max_depth / rr_depth have Mitsuba's `path` meaning: 8 and 5;
    - our `box` filter is Mitsuba's `box` rfilter (hdrfilm defaults to gaussian);
    - our diffuse is two-sided, Mitsuba's is not: every diffuse is wrapped in `twosided`;
    - our rectangle is Mitsuba's: [-1,1]^2 at z = 0, normal +z, placed by to_world;
      the transforms below are the TOML's (scale, then rotate, then translate;
      matrices row-major), and the area light emits toward its +z, turned to -y;
    - camera: fov 39.3 along x, eye (0,1,3.9) looking at (0,1,0), up +y.

    Render: mitsuba scripts/mitsuba/cornell-box.xml, or scripts/measure/bench_mitsuba.py.
-->
<scene version="3.0.0">
    <integrator type="path">
        <integer name="max_depth" value="8"/>
        <integer name="rr_depth" value="5"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="39.3"/>
        <string name="fov_axis" value="x"/>
        <transform name="to_world">
            <lookat origin="0, 1, 3.9" target="0, 1, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="256"/>
            <integer name="seed" value="0"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="256"/>
            <integer name="height" value="256"/>
            <string name="pixel_format" value="rgb"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <bsdf type="twosided" id="white">
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.725, 0.71, 0.68"/>
        </bsdf>
    </bsdf>
    <bsdf type="twosided" id="red">
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.63, 0.065, 0.05"/>
        </bsdf>
    </bsdf>
    <bsdf type="twosided" id="green">
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.14, 0.45, 0.091"/>
        </bsdf>
    </bsdf>

    <!-- the room (front side open); normals face into the room -->
    <shape type="rectangle" id="floor">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle" id="ceiling">
        <transform name="to_world">
            <rotate x="1" angle="90"/>
            <translate value="0, 2, 0"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle" id="back-wall">
        <transform name="to_world">
            <translate value="0, 1, -1"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle" id="left-wall-red">
        <transform name="to_world">
            <rotate y="1" angle="90"/>
            <translate value="-1, 1, 0"/>
        </transform>
        <ref id="red"/>
    </shape>
    <shape type="rectangle" id="right-wall-green">
        <transform name="to_world">
            <rotate y="1" angle="-90"/>
            <translate value="1, 1, 0"/>
        </transform>
        <ref id="green"/>
    </shape>

    <!-- the light: local +z turned to -y (down) -->
    <shape type="rectangle" id="light">
        <transform name="to_world">
            <scale value="0.234, 0.188, 1"/>
            <rotate x="1" angle="90"/>
            <translate value="0, 1.98, 0"/>
        </transform>
        <ref id="white"/>
        <emitter type="area">
            <rgb name="radiance" value="17, 12, 4"/>
        </emitter>
    </shape>

    <!-- short box: 0.6 x 0.6 x 0.6, centre (0.333, 0.3, 0.397), turned -17 deg about y;
         tall box: 0.6 x 1.2 x 0.6, centre (-0.326, 0.6, -0.257), turned 17.2 deg about y.
         Six rectangles each, normals outward; matrices row-major, as in the TOML. -->
    <shape type="rectangle" id="short-box-px">
        <transform name="to_world">
            <matrix value="0.087711511 0 0.956304756 0.619891427 0 0.3 0 0.3 -0.286891427 0 0.292371705 0.484711511 0 0 0 1"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle" id="short-box-nx">
        <transform name="to_world">
            <matrix value="-0.087711511 0 -0.956304756 0.046108573 0 0.3 0 0.3 0.286891427 0 -0.292371705 0.309288489 0 0 0 1"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle" id="short-box-pz">
        <transform name="to_world">
            <matrix value="0.286891427 0 -0.292371705 0.245288489 0 0.3 0 0.3 0.087711511 0 0.956304756 0.683891427 0 0 0 1"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle" id="short-box-nz">
        <transform name="to_world">
            <matrix value="-0.286891427 0 0.292371705 0.420711511 0 0.3 0 0.3 -0.087711511 0 -0.956304756 0.110108573 0 0 0 1"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle" id="short-box-top">
        <transform name="to_world">
            <matrix value="0.286891427 0.087711511 0 0.333 0 0 1 0.6 0.087711511 -0.286891427 0 0.397 0 0 0 1"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle" id="short-box-bottom">
        <transform name="to_world">
            <matrix value="0.286891427 -0.087711511 0 0.333 0 0 -1 0 0.087711511 0.286891427 0 0.397 0 0 0 1"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle" id="tall-box-px">
        <transform name="to_world">
            <matrix value="-0.088712415 0 0.955278362 -0.039416491 0 0.6 0 0.6 -0.286583509 0 -0.29570805 -0.345712415 0 0 0 1"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle" id="tall-box-nx">
        <transform name="to_world">
            <matrix value="0.088712415 0 -0.955278362 -0.612583509 0 0.6 0 0.6 0.286583509 0 0.29570805 -0.168287585 0 0 0 1"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle" id="tall-box-pz">
        <transform name="to_world">
            <matrix value="0.286583509 0 0.29570805 -0.237287585 0 0.6 0 0.6 -0.088712415 0 0.955278362 0.029583509 0 0 0 1"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle" id="tall-box-nz">
        <transform name="to_world">
            <matrix value="-0.286583509 0 -0.29570805 -0.414712415 0 0.6 0 0.6 0.088712415 0 -0.955278362 -0.543583509 0 0 0 1"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle" id="tall-box-top">
        <transform name="to_world">
            <matrix value="0.286583509 -0.088712415 0 -0.326 0 0 1 1.2 -0.088712415 -0.286583509 0 -0.257 0 0 0 1"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle" id="tall-box-bottom">
        <transform name="to_world">
            <matrix value="0.286583509 0.088712415 0 -0.326 0 0 -1 0 -0.088712415 0.286583509 0 -0.257 0 0 0 1"/>
        </transform>
        <ref id="white"/>
    </shape>
</scene>
