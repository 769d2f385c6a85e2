<!-- Textures and meshes as Mitsuba 3 reads them, for the importer's
     agreement test: matpreview's serialized meshes (uvs as stored) under a
     checkerboard with a translated to_uv and under plastic, Spot (an OBJ,
     whose v Mitsuba flips) with its bitmap, and a rectangle with a bitmap
     given by <ref>. The meshes and the image are read from ../shared. -->
<scene version="3.0.0">
    <path value="../../../shared/mitsuba-scenes/mi-matpreview/scenes/matpreview"/>
    <path value="../../../shared/meshes"/>
    <default name="spp" value="64"/>
    <default name="res" value="128"/>

    <integrator type="path"><integer name="max_depth" value="6"/></integrator>

    <sensor type="perspective">
        <float name="fov" value="35"/>
        <transform name="to_world">
            <lookat origin="4.5, -5.5, 3.4" target="0.6, 0.2, 0.6" up="0, 0, 1"/>
        </transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <emitter type="constant"><rgb name="radiance" value="0.6, 0.65, 0.7"/></emitter>
    <emitter type="point">
        <point name="position" value="3, -2, 6"/>
        <rgb name="intensity" value="30"/>
    </emitter>

    <texture type="bitmap" id="spot-texture">
        <string name="filename" value="spot_texture.png"/>
        <transform name="to_uv"><scale x="2" y="3"/><translate x="0.25" y="0.1"/></transform>
    </texture>

    <shape type="serialized">
        <string name="filename" value="matpreview.serialized"/>
        <integer name="shape_index" value="0"/>
        <transform name="to_world">
            <matrix value="3.38818 -4.06354 0 -1.74958 4.06354 3.38818 0 1.43683 0 0 5.29076 -0.0120714 0 0 0 1"/>
        </transform>
        <bsdf type="twosided"><bsdf type="diffuse">
            <texture type="checkerboard" name="reflectance">
                <rgb name="color0" value="0.7, 0.7, 0.65"/>
                <rgb name="color1" value="0.15, 0.2, 0.3"/>
                <transform name="to_uv"><scale x="5" y="7"/><translate x="0.3" y="0.2"/></transform>
            </texture>
        </bsdf></bsdf>
    </shape>

    <shape type="serialized">
        <string name="filename" value="matpreview.serialized"/>
        <integer name="shape_index" value="2"/>
        <transform name="to_world">
            <matrix value="0.614046 0.614047 0 -1.78814e-07 -0.614047 0.614046 0 2.08616e-07 0 0 0.868393 1.02569 0 0 0 1"/>
            <translate x="-0.9" y="0.6" z="0.01"/>
        </transform>
        <bsdf type="plastic">
            <texture type="checkerboard" name="diffuse_reflectance">
                <rgb name="color0" value="0.8, 0.2, 0.25"/>
                <rgb name="color1" value="0.9, 0.8, 0.2"/>
                <transform name="to_uv"><scale x="6" y="4"/></transform>
            </texture>
            <float name="int_ior" value="1.6"/>
        </bsdf>
    </shape>

    <shape type="obj">
        <string name="filename" value="spot_triangulated.obj"/>
        <transform name="to_world">
            <rotate x="1" angle="90"/>
            <rotate z="1" angle="-60"/>
            <translate x="1.2" y="-0.6" z="0.72"/>
        </transform>
        <bsdf type="twosided"><bsdf type="diffuse"><ref name="reflectance" id="spot-texture"/></bsdf></bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.8" y="0.6"/>
            <rotate x="1" angle="90"/>
            <translate x="-0.4" y="1.8" z="0.8"/>
        </transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="spot_texture.png"/>
            </texture>
        </bsdf>
    </shape>
</scene>
